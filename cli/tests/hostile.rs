//! Every subcommand, every option, hostile values: each invocation ends by itself (no hang)
//! with exit code 0, 1 or 2 and no panic or abort, and each argument the issue names gets its
//! message. Invocations whose arguments are valid run tiny problems (a 2 s closed loop, one
//! 1-second sweep case), so the walk stays quick.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// How long one invocation may take before it counts as a hang (debug builds on a loaded
/// machine included).
const HANG: Duration = Duration::from_secs(300);

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tsov-hostile-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch directory");
    d
}

/// Runs `tsov args`; `(exit code, stderr)`, or `Err` with what went wrong (signal, hang).
/// Stderr is read while the command runs, so that a long message cannot block it.
fn run(args: &[String]) -> Result<(i32, String), String> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_tsov"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("spawn: {e}"))?;
    let reader = child.stderr.take().map(|mut e| {
        std::thread::spawn(move || {
            use std::io::Read;
            let mut text = String::new();
            let _ = e.read_to_string(&mut text);
            text
        })
    });
    let started = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if started.elapsed() > HANG => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(format!("no exit after {HANG:?}"));
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(10)),
            Err(e) => return Err(format!("wait: {e}")),
        }
    };
    let stderr = reader.and_then(|r| r.join().ok()).unwrap_or_default();
    match status.code() {
        Some(c) => Ok((c, stderr)),
        None => Err(format!(
            "killed by a signal ({status}): {}",
            stderr.chars().take(300).collect::<String>()
        )),
    }
}

fn huge() -> String {
    "9".repeat(100_000)
}

fn hostile_values() -> Vec<String> {
    [
        "0",
        "-1",
        "NaN",
        "inf",
        "-inf",
        "1e308",
        "18446744073709551615",
        "",
    ]
    .iter()
    .map(|s| (*s).to_owned())
    .chain([huge(), format!("x{}", "é".repeat(20_000))])
    .collect()
}

/// One option of a subcommand and how a hostile value is put into it.
#[derive(Clone, Copy)]
enum Shape {
    /// `--opt V`.
    Plain,
    /// `--opt V,0,...` (`n` entries).
    List(usize),
    /// `--opt NAME=V`.
    Named(&'static str),
}

struct Sub {
    name: &'static str,
    base: Vec<String>,
    options: Vec<(&'static str, Shape)>,
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| (*s).to_owned()).collect()
}

fn subcommands(out: &std::path::Path) -> Vec<Sub> {
    let o = out.display().to_string();
    let zeros12 = ["0"; 12].join(",");
    let fault_options = [
        ("--plant-param", Shape::Named("K_x")),
        ("--plant-mismatch", Shape::Plain),
        ("--noise", Shape::Plain),
        ("--delay", Shape::Plain),
        ("--actuator-limit", Shape::Plain),
        ("--drop-rate", Shape::Plain),
    ];
    vec![
        Sub {
            name: "sim",
            base: strings(&["sim", "--target", "1,0", "--duration", "2"]),
            options: [
                ("--target", Shape::List(2)),
                ("--start", Shape::List(3)),
                ("--duration", Shape::Plain),
                ("--current", Shape::List(2)),
                ("--seed", Shape::Plain),
                ("--param", Shape::Named("tau")),
                ("--controller", Shape::Plain),
                ("--config", Shape::Plain),
                ("--plant", Shape::Plain),
                ("--out", Shape::Plain),
            ]
            .into_iter()
            .chain(fault_options)
            .collect(),
        },
        Sub {
            name: "solve",
            base: strings(&["solve", "--state", "0,0,0,0,0,0", "--target", "4,0"]),
            options: vec![
                ("--state", Shape::List(6)),
                ("--target", Shape::List(2)),
                ("--init", Shape::List(12)),
                ("--mode", Shape::Plain),
                ("--controller", Shape::Plain),
                ("--spec", Shape::Plain),
                ("--solver", Shape::Plain),
            ],
        },
        Sub {
            name: "solve --solver reference",
            base: strings(&[
                "solve",
                "--solver",
                "reference",
                "--config",
                "paper",
                "--state",
                "0,0,0,0,0,0",
                "--target",
                "4,0",
            ]),
            options: vec![
                ("--state", Shape::List(6)),
                ("--target", Shape::List(2)),
                ("--init", Shape::List(10)),
                ("--init", Shape::List(3)),
            ],
        },
        Sub {
            name: "eval",
            base: strings(&[
                "eval",
                "--state",
                "0,0,0,0,0,0",
                "--target",
                "4,0",
                "--controls",
                &zeros12,
            ]),
            options: vec![
                ("--controls", Shape::List(12)),
                ("--controls", Shape::List(5)),
                ("--state", Shape::List(6)),
                ("--mode", Shape::Plain),
            ],
        },
        Sub {
            name: "eval --solver reference",
            base: strings(&[
                "eval",
                "--solver",
                "reference",
                "--state",
                "0,0,0,0,0,0",
                "--target",
                "4,0",
                "--controls",
                &zeros12,
            ]),
            options: vec![
                ("--controls", Shape::List(12)),
                ("--controls", Shape::List(3)),
                ("--state", Shape::List(6)),
            ],
        },
        Sub {
            name: "sweep",
            base: strings(&[
                "sweep",
                "--cases",
                "1",
                "--duration-scale",
                "0.01",
                "--min-time-cases",
                "0",
                "--out",
                &format!("{o}/sweep"),
            ]),
            options: [
                ("--cases", Shape::Plain),
                ("--seed", Shape::Plain),
                ("--current", Shape::Plain),
                ("--duration-scale", Shape::Plain),
                ("--min-time-cases", Shape::Plain),
                ("--param", Shape::Named("tau")),
                ("--shard", Shape::Plain),
                ("--controller", Shape::Plain),
                ("--plant", Shape::Plain),
            ]
            .into_iter()
            .chain(fault_options)
            .collect(),
        },
        Sub {
            name: "paper",
            base: strings(&[
                "paper",
                "--duration",
                "1",
                "--compare-cases",
                "0",
                "--out",
                &format!("{o}/paper"),
            ]),
            options: vec![
                ("--duration", Shape::Plain),
                ("--compare-cases", Shape::Plain),
                ("--compare-seed", Shape::Plain),
                ("--config", Shape::Plain),
                ("--noise", Shape::Plain),
            ],
        },
        Sub {
            name: "deploy",
            base: strings(&["deploy", "--sensors", "1", "--out", &format!("{o}/deploy")]),
            options: vec![
                ("--sensors", Shape::Plain),
                ("--seed", Shape::Plain),
                ("--noise", Shape::Plain),
            ],
        },
        Sub {
            name: "bench",
            base: strings(&[
                "bench",
                "--steps",
                "1",
                "--reference-targets",
                "0",
                "--panoc-targets",
                "0",
                "--instruction-steps",
                "0",
                "--json",
            ]),
            options: vec![
                ("--steps", Shape::Plain),
                ("--reference-targets", Shape::Plain),
                ("--panoc-targets", Shape::Plain),
                ("--panoc-tol", Shape::Plain),
                ("--panoc-max-iter", Shape::Plain),
                ("--instruction-steps", Shape::Plain),
            ],
        },
        Sub {
            name: "gen",
            base: strings(&["gen", "--stats"]),
            options: vec![("--spec", Shape::Plain)],
        },
        Sub {
            name: "check",
            base: strings(&["check"]),
            options: vec![("--json", Shape::Plain)],
        },
        Sub {
            name: "merge",
            base: strings(&["merge", "--out", &format!("{o}/merged")]),
            options: vec![("--out", Shape::Plain)],
        },
    ]
}

/// `base` with `option` set to `value` (replacing the option's value in `base` if present;
/// `--out` values go under the scratch directory so that no invocation writes elsewhere).
fn with_option(base: &[String], option: &str, shape: Shape, value: &str) -> Vec<String> {
    let v = match shape {
        Shape::Plain => value.to_owned(),
        // The hostile value first, the others plain: an argument stays below the system's
        // limit on one argument's length.
        Shape::List(n) => std::iter::once(value)
            .chain(std::iter::repeat_n("0", n - 1))
            .collect::<Vec<_>>()
            .join(","),
        Shape::Named(name) => format!("{name}={value}"),
    };
    let mut args = base.to_vec();
    match args.iter().position(|a| a == option) {
        Some(i) if matches!(shape, Shape::Plain | Shape::List(_)) && i + 1 < args.len() => {
            args[i + 1] = v;
        }
        _ => {
            args.push(option.to_owned());
            args.push(v);
        }
    }
    args
}

#[test]
fn every_subcommand_survives_hostile_values() {
    let out = scratch("walk");
    let mut jobs = Vec::new();
    for sub in subcommands(&out) {
        for (option, shape) in &sub.options {
            for value in hostile_values() {
                let mut args = with_option(&sub.base, option, *shape, &value);
                if *option == "--out" {
                    let i = args.len() - 1;
                    args[i] = out.join(&args[i]).display().to_string();
                }
                if sub.name == "merge" {
                    args.push(out.join("no-such-shard").display().to_string());
                }
                jobs.push((sub.name, option.to_string(), value.len(), args));
            }
        }
    }
    let failures = std::sync::Mutex::new(Vec::new());
    let next = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| {
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some((sub, option, len, args)) = jobs.get(k) else {
                        break;
                    };
                    let shown = if *len > 40 {
                        format!("<{len} characters>")
                    } else {
                        args.last().cloned().unwrap_or_default()
                    };
                    let verdict = match run(args) {
                        Ok((code, stderr)) if (0..=2).contains(&code) => {
                            if stderr.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
                                Some(format!("panicked: {stderr}"))
                            } else if stderr.len() > 4096 {
                                Some(format!("a {} byte message", stderr.len()))
                            } else {
                                None
                            }
                        }
                        Ok((code, stderr)) => Some(format!("exit code {code}: {stderr}")),
                        Err(e) => Some(e),
                    };
                    if let Some(v) = verdict {
                        let mut f = failures.lock().unwrap_or_else(|e| e.into_inner());
                        f.push(format!("tsov {sub} {option} {shown}: {v}"));
                    }
                }
            });
        }
    });
    let failures = failures.into_inner().unwrap_or_else(|e| e.into_inner());
    assert!(
        failures.is_empty(),
        "{} of {} invocations failed:\n{}",
        failures.len(),
        jobs.len(),
        failures.join("\n")
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// The arguments the issue names, each with the message it now gets (exit code 2, before
/// any work).
#[test]
fn named_hostile_arguments_get_their_messages() {
    let out = scratch("named");
    let o = |d: &str| out.join(d).display().to_string();
    let zeros = |n: usize| vec!["0"; n].join(",");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            strings(&["eval", "--solver", "reference", "--state", "0,0,0,0,0,0"])
                .into_iter()
                .chain(strings(&["--target", "4,0", "--controls", &zeros(4)]))
                .collect(),
            "--controls: expected 12 comma-separated numbers",
        ),
        (
            strings(&["solve", "--config", "beat", "--solver", "reference"])
                .into_iter()
                .chain(strings(&["--state", "0,0,0,0,0,0", "--target", "4,0"]))
                .collect(),
            "--config beat: solve and eval take the fish's state of 6",
        ),
        (
            strings(&["eval", "--config", "beat", "--state", "0,0,0,0,0,0"])
                .into_iter()
                .chain(strings(&["--target", "4,0", "--controls", &zeros(12)]))
                .collect(),
            "--config beat",
        ),
        (
            strings(&["sweep", "--cases", "18446744073709551615", "--out", &o("s")]),
            "must be a whole number from 1 to 100000",
        ),
        (
            strings(&["bench", "--steps", "18446744073709551615"]),
            "must be a whole number from 1 to 100000",
        ),
        (
            strings(&["bench", "--panoc-tol", "0"]),
            "must be a number in [1e-14, 1]",
        ),
        (
            strings(&["bench", "--panoc-tol", "NaN"]),
            "must be a number in",
        ),
        (
            strings(&["bench", "--panoc-tol", "-1"]),
            "must be a number in",
        ),
        (
            strings(&["bench", "--panoc-max-iter", "0"]),
            "must be a whole number from 1 to 1000000",
        ),
        (
            strings(&["sim", "--target", "4,0", "--duration", "1e308"]),
            "must be a number in (0, 86400] s",
        ),
        (
            strings(&["sweep", "--duration-scale", "1e308", "--out", &o("s")]),
            "must be a number in (0, 100]",
        ),
        (
            strings(&["sim", "--target", "1e308,0"]),
            "--target: item 1 `1e308` is beyond",
        ),
        (
            strings(&["sweep", "--plant-param", "K_x=-2", "--out", &o("s")]),
            "must be finite, nonzero and of the sign of its Table 1 value",
        ),
        (
            strings(&["sweep", "--plant-param", "K_q=2", "--out", &o("s")]),
            "unknown plant parameter `K_q`",
        ),
        (
            strings(&["sweep", "--shard", "3/3", "--out", &o("s")]),
            "expected K/N with integers 0 <= K < N",
        ),
        (
            strings(&["sim", "--target", "4,0", "--param", "tau=-8"]),
            "parameter `tau` = -8: must be positive",
        ),
        (
            strings(&["sweep", "--param", "q1_vel=-1", "--out", &o("s")]),
            "a cost weight must be non-negative",
        ),
    ];
    for (args, message) in cases {
        let (code, stderr) = run(&args).unwrap_or_else(|e| panic!("tsov {args:?}: {e}"));
        assert_eq!(code, 2, "tsov {args:?}: {stderr}");
        assert!(
            stderr.contains(message),
            "tsov {args:?}: `{stderr}` lacks `{message}`"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}
