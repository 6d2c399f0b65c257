//! `tsov-fuzz TARGET [--seconds S] [--seed N] [--corpus DIR] [--crashes DIR] [--grow]`:
//! runs the `front` or `step` target for `S` seconds (default 30) from the corpus in `DIR`
//! (default `fuzz/corpus/TARGET`), mutating and generating inputs with seed `N`. Crashing
//! inputs are written to the crashes directory (default `fuzz/crashes/TARGET`); the exit
//! status is 1 when there was any. `--grow` adds the inputs with a new outcome class to the
//! corpus directory.

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use tsov_fuzz::rng::Rng;
use tsov_fuzz::{front, grammar, mutate, step};

/// An input slower than this (seconds) that is the slowest so far is written to the crashes
/// directory as `slowest-SEED` for inspection.
const SLOW_SECONDS: f64 = 2.0;

struct Args {
    target: String,
    seconds: f64,
    seed: u64,
    corpus: PathBuf,
    crashes: PathBuf,
    grow: bool,
}

fn parse_args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let target = it.next().ok_or("usage: tsov-fuzz front|step [--seconds S] [--seed N] [--corpus DIR] [--crashes DIR] [--grow]")?;
    if target != "front" && target != "step" {
        return Err(format!(
            "unknown target `{target}`; expected `front` or `step`"
        ));
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut a = Args {
        corpus: root.join("corpus").join(&target),
        crashes: root.join("crashes").join(&target),
        target,
        seconds: 30.0,
        seed: 1,
        grow: false,
    };
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("`{flag}` needs a value"));
        match flag.as_str() {
            "--seconds" => {
                a.seconds = value()?
                    .parse()
                    .map_err(|_| "`--seconds` takes a number".to_string())?;
                if !(a.seconds.is_finite() && (0.0..=86_400.0).contains(&a.seconds)) {
                    return Err("`--seconds` must be between 0 and 86400".to_string());
                }
            }
            "--seed" => {
                a.seed = value()?
                    .parse()
                    .map_err(|_| "`--seed` takes an unsigned integer".to_string())?
            }
            "--corpus" => a.corpus = PathBuf::from(value()?),
            "--crashes" => a.crashes = PathBuf::from(value()?),
            "--grow" => a.grow = true,
            other => return Err(format!("unknown option `{other}`")),
        }
    }
    Ok(a)
}

fn load(dir: &PathBuf) -> Vec<Vec<u8>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.sort();
    files.iter().filter_map(|f| std::fs::read(f).ok()).collect()
}

fn mutate_bytes(rng: &mut Rng, b: &[u8]) -> Vec<u8> {
    let mut v = b.to_vec();
    for _ in 0..1 + rng.below(8) {
        let at = rng.below(v.len() + 1);
        match rng.below(4) {
            0 if !v.is_empty() => {
                let i = at.min(v.len() - 1);
                v[i] = rng.next_u64() as u8;
            }
            1 => v.insert(at, rng.next_u64() as u8),
            2 if !v.is_empty() => {
                v.remove(at.min(v.len() - 1));
            }
            _ => {
                let x = *rng.pick(&[f64::NAN, f64::INFINITY, -0.0, 1e308, 5e-324, -1e9]);
                v.insert(at, 255);
                for (k, byte) in x.to_le_bytes().iter().enumerate() {
                    v.insert((at + 1 + k).min(v.len()), *byte);
                }
            }
        }
    }
    v
}

fn main() -> ExitCode {
    let a = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    // A panic is a finding, reported by the target; keep the default hook quiet.
    std::panic::set_hook(Box::new(|_| {}));
    let mut rng = Rng::new(a.seed);
    let mut corpus = load(&a.corpus);
    if corpus.is_empty() {
        corpus.push(Vec::new());
    }
    let run = |input: &[u8]| -> Result<String, String> {
        if a.target == "front" {
            front(&String::from_utf8_lossy(input)).map(|o| o.class)
        } else {
            step(input).map(|o| o.class)
        }
    };
    let mut classes = BTreeSet::new();
    for c in &corpus {
        if let Ok(cl) = run(c) {
            classes.insert(cl);
        }
    }
    let start = Instant::now();
    let budget = Duration::from_secs_f64(a.seconds);
    let (mut execs, mut crashes, mut slowest) = (0u64, 0u64, Duration::ZERO);
    while start.elapsed() < budget {
        let base = &corpus[rng.below(corpus.len())];
        let input: Vec<u8> = if a.target == "front" {
            if rng.one_in(4) {
                grammar::spec(&mut rng).into_bytes()
            } else {
                let other = String::from_utf8_lossy(&corpus[rng.below(corpus.len())]).into_owned();
                mutate::mutate(&mut rng, &String::from_utf8_lossy(base), &other).into_bytes()
            }
        } else if rng.one_in(8) {
            (0..rng.below(256)).map(|_| rng.next_u64() as u8).collect()
        } else {
            mutate_bytes(&mut rng, base)
        };
        let t = Instant::now();
        let r = run(&input);
        let took = t.elapsed();
        if took > slowest {
            slowest = took;
            if took.as_secs_f64() > SLOW_SECONDS {
                // Kept for inspection (not a crash): the slowest input so far.
                let _ = std::fs::create_dir_all(&a.crashes);
                let _ = std::fs::write(a.crashes.join(format!("slowest-{}", a.seed)), &input);
            }
        }
        execs += 1;
        match r {
            Ok(class) => {
                if classes.insert(class) {
                    if a.grow {
                        let _ = std::fs::create_dir_all(&a.corpus);
                        let _ =
                            std::fs::write(a.corpus.join(format!("g{:05}", classes.len())), &input);
                    }
                    corpus.push(input);
                }
            }
            Err(msg) => {
                crashes += 1;
                let _ = std::fs::create_dir_all(&a.crashes);
                let path = a.crashes.join(format!("crash-{}-{execs}", a.seed));
                let _ = std::fs::write(&path, &input);
                eprintln!("crash: {msg} (input in {})", path.display());
            }
        }
    }
    println!(
        "{}: {execs} executions in {:.1} s, {} outcome classes, corpus {}, slowest input {:.3} s, {crashes} crashes (seed {})",
        a.target,
        start.elapsed().as_secs_f64(),
        classes.len(),
        corpus.len(),
        slowest.as_secs_f64(),
        a.seed
    );
    if crashes == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}
