//! Errors carry one `error:` label: a spec error is printed as the front end renders it
//! (`file:line:col: error: …`), and a codegen error with its own label is not prefixed again.

use std::process::Command;

fn gen_stderr(name: &str, src: &str) -> String {
    let dir = std::env::temp_dir().join(format!("tsov-error-label-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join(name);
    std::fs::write(&path, src).expect("write spec");
    let out = Command::new(env!("CARGO_BIN_EXE_tsov"))
        .args(["gen", "--spec"])
        .arg(&path)
        .output()
        .expect("run tsov");
    assert!(!out.status.success(), "{name} was accepted");
    let _ = std::fs::remove_dir_all(&dir);
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn spec_errors_have_one_label() {
    let e = gen_stderr("bad.nmpc", "model m;\nstate x;\nder x = y;\n");
    let first = e.lines().next().unwrap_or("");
    assert!(first.contains("bad.nmpc:1:7: error: "), "{e}");
    assert!(!first.starts_with("error:"), "{e}");
    assert!(!e.contains("error: error:"), "{e}");
}

#[test]
fn a_nul_byte_is_reported_where_it_is() {
    let e = gen_stderr("nul.nmpc", "model m;\nstate x;\0\n");
    assert!(e.contains("nul.nmpc:2:9: error: a NUL byte"), "{e}");
}

#[test]
fn name_clash_has_one_label() {
    // `NX` is a generated constant of the module; a state named so would clash.
    let e = gen_stderr(
        "clash.nmpc",
        "model m;\nstate NX;\ninput F in -1.0..=1.0;\nder NX = F;\noutput e = NX;\n\
         horizon { N = 3, dt = 0.1, Tc = 1, integrator = rk4, substeps = 1 }\n\
         mode a { outputs { e: 1.0 } inputs { F: 0.1 } }\ncontroller c { modes a; }\n",
    );
    assert!(e.contains("clash"), "{e}");
    assert!(!e.contains("error: error:"), "{e}");
    assert!(e.starts_with("error: ") || e.contains(": error: "), "{e}");
}
