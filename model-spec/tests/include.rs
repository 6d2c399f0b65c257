//! `include`: specs written to a temp dir, resolved from the file system (`load_file`,
//! `parse_file`) and from a loader (`parse_with_loader`); every failure a clear error at the
//! `include` or inside the included file.

use std::path::{Path, PathBuf};

use tsov_model_spec::spec::ModelSpec;
use tsov_model_spec::{MAX_INCLUDE_DEPTH, load_file, parse_file, parse_str, parse_with_loader};

/// The plant: a mass on a line.
const PLANT: &str = "\
//! A mass on a line.
/// Mass (kg).
const m = 2.0;
state x;
state v;
input F in -1.0..=1.0;
der x = v;
der v = F / m;
";

/// The rest of a cart spec, after its model line and the plant.
const COST: &str = "\
output e = 1.0 - x;
horizon { N = 10, dt = 0.1, Tc = 3, integrator = rk4, substeps = 1 }
mode track { outputs { e: 10.0 } inputs { F: 0.1 } }
controller main { modes track; }
";

/// A fresh temp dir for one test, removed when dropped.
struct TempDir(PathBuf);

impl TempDir {
    fn new(test: &str) -> Self {
        let dir = std::env::temp_dir().join(format!(
            "tsov-model-spec-include-{}-{test}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir");
        TempDir(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

impl std::ops::Deref for TempDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

/// Writes `files` (`(relative path, text)`) under `dir`.
fn write(dir: &Path, files: &[(&str, &str)]) {
    for (rel, text) in files {
        let path = dir.join(rel);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).expect("dir");
        }
        std::fs::write(&path, text).expect("write");
    }
}

/// The error of loading `dir/root`, as text, with `dir` shown as `DIR`.
fn error_of(dir: &Path, root: &str) -> String {
    match load_file(&dir.join(root)) {
        Ok(_) => panic!("expected an error loading {root}"),
        Err(e) => e.to_string().replace(&dir.display().to_string(), "DIR"),
    }
}

/// `s` with every position zeroed, to compare specs read from different layouts.
fn without_positions(mut s: ModelSpec) -> ModelSpec {
    let zero = Default::default();
    s.consts.iter_mut().for_each(|x| x.pos = zero);
    s.params.iter_mut().for_each(|x| x.pos = zero);
    s.states.iter_mut().for_each(|x| x.pos = zero);
    s.inputs.iter_mut().for_each(|x| x.pos = zero);
    s.lets.iter_mut().for_each(|x| x.pos = zero);
    s.outputs.iter_mut().for_each(|x| x.pos = zero);
    s.constraints.iter_mut().for_each(|x| x.pos = zero);
    s.input_constraints.iter_mut().for_each(|x| x.pos = zero);
    s.modes.iter_mut().for_each(|x| x.pos = zero);
    for c in &mut s.controllers {
        c.pos = zero;
        c.switches.iter_mut().for_each(|w| w.pos = zero);
    }
    s
}

#[test]
fn an_include_is_its_items_in_place() {
    let tmp = TempDir::new("in_place");
    let dir: &Path = &tmp;
    let root = format!("/// A cart.\nmodel cart;\ninclude \"plant/mass.nmpc\";\n{COST}");
    write(dir, &[("cart.nmpc", &root), ("plant/mass.nmpc", PLANT)]);
    let loaded = load_file(&dir.join("cart.nmpc")).unwrap_or_else(|e| panic!("{e}"));

    let names: Vec<String> = loaded.files().map(str::to_string).collect();
    let d = dir.display();
    assert_eq!(
        names,
        [format!("{d}/cart.nmpc"), format!("{d}/plant/mass.nmpc")]
    );
    assert_eq!(loaded.sources[1].text, PLANT);
    // Positions point into their own file.
    let v = &loaded.spec.states[1];
    assert_eq!((v.pos.file, v.pos.line, v.pos.column), (1, 5, 7));
    let e = &loaded.spec.outputs[0];
    assert_eq!((e.pos.file, e.pos.line), (0, 4));
    // The included file's `//!` text is not the model's doc; its items keep their docs.
    assert_eq!(loaded.spec.doc, "A cart.");
    assert_eq!(loaded.spec.consts[0].doc, "Mass (kg).");

    // The same spec as the one file with the plant written in place.
    let flat_plant = PLANT.trim_start_matches("//! A mass on a line.\n");
    let flat = format!("/// A cart.\nmodel cart;\n{flat_plant}{COST}");
    let one = parse_str(&flat, "flat.nmpc").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        without_positions(loaded.spec.clone()),
        without_positions(one)
    );
    assert_eq!(
        parse_file(&dir.join("cart.nmpc")).unwrap_or_else(|e| panic!("{e}")),
        loaded.spec
    );
}

#[test]
fn the_combined_source_is_the_file_alone_without_includes() {
    let tmp = TempDir::new("combined");
    let dir: &Path = &tmp;
    let single = format!(
        "model cart;\n{}{COST}",
        PLANT.replace("//! A mass on a line.\n", "")
    );
    let root = format!("model cart;\ninclude \"mass.nmpc\";\n{COST}");
    write(
        dir,
        &[
            ("single.nmpc", &single),
            ("cart.nmpc", &root),
            ("mass.nmpc", PLANT),
        ],
    );
    let one = load_file(&dir.join("single.nmpc")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(one.combined_source(), single);
    let two = load_file(&dir.join("cart.nmpc")).unwrap_or_else(|e| panic!("{e}"));
    let combined = two.combined_source();
    assert!(combined.starts_with(&root), "{combined}");
    assert!(combined.ends_with(PLANT), "{combined}");
    // No directory in it: the same files elsewhere give the same text.
    assert!(!combined.contains(&dir.display().to_string()));
}

#[test]
fn errors_inside_an_included_file_name_that_file() {
    let tmp = TempDir::new("inner_errors");
    let dir: &Path = &tmp;
    let root = format!("model cart;\ninclude \"plant/mass.nmpc\";\n{COST}");
    write(
        dir,
        &[
            ("cart.nmpc", &root),
            ("plant/mass.nmpc", &PLANT.replace("F / m", "F / mm")),
        ],
    );
    assert_eq!(
        error_of(dir, "cart.nmpc"),
        "DIR/plant/mass.nmpc:8:13: error: unknown name `mm`; did you mean `m`?\n  |\n\
         8 | der v = F / mm;\n  |             ^"
    );
    write(
        dir,
        &[("plant/mass.nmpc", &PLANT.replace("der x = v;", "der x = v"))],
    );
    assert_eq!(
        error_of(dir, "cart.nmpc"),
        "DIR/plant/mass.nmpc:7:10: error: expected `;`\n  |\n7 | der x = v\n  |          ^"
    );
}

#[test]
fn messages_across_files_say_which_file() {
    let tmp = TempDir::new("across");
    let dir: &Path = &tmp;
    let root = format!("model cart;\ninclude \"mass.nmpc\";\nconst m = 3.0;\n{COST}");
    write(dir, &[("cart.nmpc", &root), ("mass.nmpc", PLANT)]);
    assert_eq!(
        error_of(dir, "cart.nmpc"),
        "DIR/cart.nmpc:3:7: error: duplicate name `m`: already declared as a constant at \
         DIR/mass.nmpc:3:7\n  |\n3 | const m = 3.0;\n  |       ^"
    );
}

#[test]
fn paths_are_relative_to_the_including_file() {
    let tmp = TempDir::new("relative");
    let dir: &Path = &tmp;
    let root = format!("model cart;\ninclude \"plant/parts.nmpc\";\n{COST}");
    let parts = "include \"./states.nmpc\";\ninclude \"../common/mass.nmpc\";\n";
    let states = "state x;\nstate v;\ninput F in -1.0..=1.0;\n";
    let mass = "const m = 2.0;\nder x = v;\nder v = F / m;\n";
    write(
        dir,
        &[
            ("cart.nmpc", &root),
            ("plant/parts.nmpc", parts),
            ("plant/states.nmpc", states),
            ("common/mass.nmpc", mass),
        ],
    );
    let loaded = load_file(&dir.join("cart.nmpc")).unwrap_or_else(|e| panic!("{e}"));
    let d = dir.display();
    let names: Vec<String> = loaded.files().map(str::to_string).collect();
    assert_eq!(
        names,
        [
            format!("{d}/cart.nmpc"),
            format!("{d}/plant/parts.nmpc"),
            format!("{d}/plant/states.nmpc"),
            format!("{d}/common/mass.nmpc"),
        ]
    );
    assert_eq!(loaded.spec.states.len(), 2);
}

#[test]
fn a_missing_file_is_an_error_at_its_include() {
    let tmp = TempDir::new("missing");
    let dir: &Path = &tmp;
    let root = format!("model cart;\ninclude \"plant/none.nmpc\";\n{COST}");
    write(dir, &[("cart.nmpc", &root)]);
    let e = error_of(dir, "cart.nmpc");
    assert!(
        e.starts_with(
            "DIR/cart.nmpc:2:9: error: cannot read the included file `DIR/plant/none.nmpc`: "
        ),
        "{e}"
    );
    assert!(
        e.ends_with("\n  |\n2 | include \"plant/none.nmpc\";\n  |         ^"),
        "{e}"
    );
    let e = error_of(dir, "none.nmpc");
    assert!(
        e.starts_with("DIR/none.nmpc:0:0: error: cannot read the spec: "),
        "{e}"
    );
}

#[test]
fn include_cycles_are_errors() {
    let tmp = TempDir::new("cycle");
    let dir: &Path = &tmp;
    let root = format!("model cart;\ninclude \"a.nmpc\";\n{COST}");
    write(
        dir,
        &[
            ("cart.nmpc", &root),
            ("a.nmpc", "include \"sub/b.nmpc\";\n"),
            ("sub/b.nmpc", "state x;\ninclude \"../a.nmpc\";\n"),
            ("self.nmpc", "model s;\ninclude \"self.nmpc\";\n"),
        ],
    );
    assert_eq!(
        error_of(dir, "cart.nmpc"),
        "DIR/sub/b.nmpc:2:9: error: include cycle: DIR/a.nmpc includes DIR/sub/b.nmpc \
         includes DIR/a.nmpc\n  |\n2 | include \"../a.nmpc\";\n  |         ^"
    );
    let e = error_of(dir, "self.nmpc");
    assert!(
        e.starts_with(
            "DIR/self.nmpc:2:9: error: include cycle: DIR/self.nmpc includes DIR/self.nmpc"
        ),
        "{e}"
    );
}

#[test]
fn a_file_is_included_once() {
    let tmp = TempDir::new("twice");
    let dir: &Path = &tmp;
    let root = format!("model cart;\ninclude \"mass.nmpc\";\ninclude \"./mass.nmpc\";\n{COST}");
    write(dir, &[("cart.nmpc", &root), ("mass.nmpc", PLANT)]);
    assert_eq!(
        error_of(dir, "cart.nmpc"),
        "DIR/cart.nmpc:3:9: error: `DIR/mass.nmpc` is already included (first at \
         DIR/cart.nmpc:2:9); a file may be included once\n  |\n\
         3 | include \"./mass.nmpc\";\n  |         ^"
    );
}

#[test]
fn includes_nest_a_bounded_depth() {
    let tmp = TempDir::new("depth");
    let dir: &Path = &tmp;
    let chain = |depth: usize| {
        let mut files = vec![(
            "cart.nmpc".to_string(),
            format!("model cart;\ninclude \"f1.nmpc\";\n{COST}"),
        )];
        for k in 1..depth {
            files.push((
                format!("f{k}.nmpc"),
                format!("include \"f{}.nmpc\";\n", k + 1),
            ));
        }
        files.push((format!("f{depth}.nmpc"), PLANT.to_string()));
        let files: Vec<(&str, &str)> = files
            .iter()
            .map(|(a, b)| (a.as_str(), b.as_str()))
            .collect();
        write(dir, &files);
    };
    chain(MAX_INCLUDE_DEPTH);
    let loaded = load_file(&dir.join("cart.nmpc")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(loaded.sources.len(), MAX_INCLUDE_DEPTH + 1);
    chain(MAX_INCLUDE_DEPTH + 1);
    let last = MAX_INCLUDE_DEPTH;
    assert_eq!(
        error_of(dir, "cart.nmpc"),
        format!(
            "DIR/f{last}.nmpc:1:9: error: includes nested too deep: at most {last} levels \
             below the spec\n  |\n1 | include \"f{}.nmpc\";\n  |         ^",
            last + 1
        )
    );
}

#[test]
fn an_include_takes_no_doc_comment() {
    let tmp = TempDir::new("doc");
    let dir: &Path = &tmp;
    let root = format!("model cart;\n/// The plant.\ninclude \"mass.nmpc\";\n{COST}");
    write(dir, &[("cart.nmpc", &root), ("mass.nmpc", PLANT)]);
    let e = error_of(dir, "cart.nmpc");
    assert!(
        e.starts_with("DIR/cart.nmpc:3:9: error: an `include` takes no `///` doc comment"),
        "{e}"
    );
}

#[test]
fn parse_str_rejects_include() {
    let src = format!("model cart;\ninclude \"mass.nmpc\";\n{COST}");
    let e = parse_str(&src, "cart.nmpc").expect_err("no file system");
    assert_eq!(
        e.to_string(),
        "cart.nmpc:2:9: error: `include` needs the files it names: this spec is parsed from \
         text alone (`parse_str`); parse it with `parse_file` or `parse_with_loader`\n  |\n\
         2 | include \"mass.nmpc\";\n  |         ^"
    );
}

#[test]
fn a_loader_serves_names_it_is_asked_for() {
    let root = format!("model cart;\ninclude \"../plant/mass.nmpc\";\n{COST}");
    let mut asked = Vec::new();
    let loaded = parse_with_loader("specs/cart.nmpc", |name| {
        asked.push(name.to_string());
        match name {
            "specs/cart.nmpc" => Ok(root.clone()),
            "plant/mass.nmpc" => Ok(PLANT.to_string()),
            _ => Err(std::io::ErrorKind::NotFound.into()),
        }
    })
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(asked, ["specs/cart.nmpc", "plant/mass.nmpc"]);
    assert_eq!(loaded.spec.name, "cart");
}
