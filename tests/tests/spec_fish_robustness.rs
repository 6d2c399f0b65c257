//! No input makes the front end panic: seeded random mutations of the fish spec (of the spec
//! itself or of a file it includes) either parse or give an error whose position lies inside
//! the file it names.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use tsov_model_spec::parse_with_loader;

/// The spec's name in these tests; the included files are named relative to it.
const ROOT: &str = "fish.nmpc";

/// `(name, text)` of the fish spec (as [`ROOT`]) and of every file it includes.
fn fish_files() -> Vec<(String, String)> {
    let specs = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .join("fish/specs");
    let loaded = tsov_model_spec::load_file(&specs.join("robotic_fish.nmpc"))
        .unwrap_or_else(|e| panic!("{e}"));
    let mut files = Vec::new();
    for (k, s) in loaded.sources.iter().enumerate() {
        let name = if k == 0 {
            ROOT.to_string()
        } else {
            let rel = Path::new(&s.name)
                .strip_prefix(&specs)
                .expect("under fish/specs");
            rel.display().to_string()
        };
        files.push((name, s.text.clone()));
    }
    assert!(files.len() > 1, "the fish spec includes its physics");
    files
}

struct Rng(u64);
impl Rng {
    fn below(&mut self, n: usize) -> usize {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 % n.max(1) as u64) as usize
    }
}

/// One random edit: delete, duplicate or replace a character, or truncate.
fn mutate(src: &str, rng: &mut Rng) -> String {
    let chars: Vec<char> = src.chars().collect();
    let i = rng.below(chars.len());
    let mut out = chars.clone();
    match rng.below(4) {
        0 => {
            out.remove(i);
        }
        1 => out.insert(i, chars[i]),
        2 => {
            const ALPHABET: &[char] = &[
                '(', ')', '{', '}', ';', ',', '-', '*', '/', '<', '=', '>', '0', '.', 'e', 'x',
                '"', '!', '&', '|', '^', ':', '#', ' ', '\n',
            ];
            out[i] = ALPHABET[rng.below(ALPHABET.len())];
        }
        _ => out.truncate(i),
    }
    out.into_iter().collect()
}

#[test]
fn random_mutations_never_panic() {
    let fish = fish_files();
    let seed = 0x5eed_cafe_u64;
    let mut rng = Rng(seed);
    let mut errors = 0;
    for k in 0..400 {
        let mut files = fish.clone();
        let which = rng.below(files.len());
        for _ in 0..=rng.below(3) {
            files[which].1 = mutate(&files[which].1, &mut rng);
        }
        let load = |name: &str| {
            files
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, text)| text.clone())
                .ok_or_else(|| std::io::ErrorKind::NotFound.into())
        };
        let result = catch_unwind(AssertUnwindSafe(|| parse_with_loader(ROOT, load)));
        let mutated = &files[which];
        let Ok(result) = result else {
            panic!(
                "the front end panicked on mutation {k} (seed {seed:#x}) of {}:\n{}",
                mutated.0, mutated.1
            );
        };
        if let Err(e) = result {
            errors += 1;
            let Some((_, text)) = files.iter().find(|(n, _)| *n == e.file) else {
                panic!("mutation {k} (seed {seed:#x}): the error names no file read\n{e}");
            };
            let lines = text.lines().count().max(1);
            assert!(
                (1..=lines).contains(&e.line) && e.column >= 1,
                "mutation {k} (seed {seed:#x}) of {}: position {}:{} outside {}\n{e}",
                mutated.0,
                e.line,
                e.column,
                e.file
            );
        }
    }
    // Most mutations break the spec; if none did, nothing was tested.
    assert!(errors > 200, "only {errors} of 400 mutations were rejected");
}
