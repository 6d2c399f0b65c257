//! No input makes the front end panic: seeded random mutations of the fish spec either
//! parse or give an error whose position lies inside the source.

use std::panic::{AssertUnwindSafe, catch_unwind};

use tsov_model_spec::parse_str;

const FISH: &str = include_str!("../../fish/specs/robotic_fish.nmpc");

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
    let seed = 0x5eed_cafe_u64;
    let mut rng = Rng(seed);
    let mut errors = 0;
    for k in 0..400 {
        let mut src = FISH.to_string();
        for _ in 0..=rng.below(3) {
            src = mutate(&src, &mut rng);
        }
        let result = catch_unwind(AssertUnwindSafe(|| parse_str(&src, "fish.nmpc")));
        let Ok(result) = result else {
            panic!("parse_str panicked on mutation {k} (seed {seed:#x}):\n{src}");
        };
        if let Err(e) = result {
            errors += 1;
            let lines = src.lines().count().max(1);
            assert!(
                (1..=lines).contains(&e.line) && e.column >= 1,
                "mutation {k} (seed {seed:#x}): position {}:{} outside the source\n{e}",
                e.line,
                e.column
            );
            let text = e.to_string();
            assert!(text.starts_with("fish.nmpc:"), "{text}");
        }
    }
    // Most mutations break the spec; if none did, nothing was tested.
    assert!(errors > 200, "only {errors} of 400 mutations were rejected");
}
