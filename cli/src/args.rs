//! Argument validation: every number the CLI takes is parsed and range-checked by clap before
//! a command starts, with a message that states the allowed range. The ranges are the
//! command's limits, chosen so that no argument can make a command allocate without bound,
//! run without end or hand a solver a value it cannot take.

/// Most random cases of `sweep` (and the largest `--min-time-cases`).
pub const MAX_CASES: usize = 100_000;
/// Longest simulated time of `sim` and `paper` (s): one day.
pub const MAX_DURATION_S: f64 = 86_400.0;
/// Largest `--duration-scale` of `sweep` (the longest case is then 190 s × 100).
pub const MAX_DURATION_SCALE: f64 = 100.0;
/// Largest water-current speed (m/s): sixty times the fish's top speed.
pub const MAX_CURRENT_MPS: f64 = 10.0;
/// Largest coordinate of a target, start or state entry (m, rad, m/s).
pub const MAX_COORDINATE: f64 = 1e9;
/// Largest magnitude of a spec-parameter override.
pub const MAX_PARAM: f64 = 1e12;
/// Most control steps of `bench` per closed loop.
pub const MAX_BENCH_STEPS: usize = 100_000;

/// A value of `text` for an error message: long arguments are cut.
pub fn shown(text: &str) -> String {
    tsov_fish::short(text)
}

/// A parser of whole numbers in `lo..=hi`.
pub fn count(lo: usize, hi: usize) -> impl Fn(&str) -> Result<usize, String> + Clone + Send + Sync {
    move |text: &str| {
        let range = || format!("must be a whole number from {lo} to {hi}");
        let t = text.trim();
        if t.is_empty() || !t.bytes().all(|b| b.is_ascii_digit()) {
            return Err(format!("`{}`: {}", shown(text), range()));
        }
        match t.parse::<usize>() {
            Ok(v) if (lo..=hi).contains(&v) => Ok(v),
            _ => Err(format!("`{}`: {}", shown(text), range())),
        }
    }
}

/// How a [`real`] range treats its lower end.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Low {
    /// `lo` itself is allowed.
    Closed,
    /// Only values above `lo`.
    Open,
}

/// A parser of finite numbers in `[lo, hi]` or `(lo, hi]`, naming the unit in the message.
pub fn real(
    lo: f64,
    low: Low,
    hi: f64,
    unit: &'static str,
) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync {
    move |text: &str| {
        let open = if low == Low::Open { "(" } else { "[" };
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        let range = format!("must be a number in {open}{}, {}]{unit}", num(lo), num(hi));
        let v: f64 = text
            .trim()
            .parse()
            .map_err(|_| format!("`{}`: {range}", shown(text)))?;
        let above = match low {
            Low::Closed => v >= lo,
            Low::Open => v > lo,
        };
        if v.is_finite() && above && v <= hi {
            Ok(v)
        } else {
            Err(format!("`{}`: {range}", shown(text)))
        }
    }
}

/// A bound as a message shows it: `1e-14` rather than `0.00000000000001`.
fn num(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e6) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A parser of probabilities in `[0, 1)`.
pub fn rate(text: &str) -> Result<f64, String> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("`{}`: must be a number in [0, 1)", shown(text)))?;
    if (0.0..1.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("`{}`: must be a number in [0, 1)", shown(text)))
    }
}

/// Parses a `NAME=VALUE` override with a finite value of magnitude at most [`MAX_PARAM`].
pub fn name_value(text: &str) -> Result<(String, f64), String> {
    let (n, v) = text
        .split_once('=')
        .ok_or_else(|| format!("expected NAME=VALUE, got `{}`", shown(text)))?;
    let value: f64 = v
        .trim()
        .parse()
        .map_err(|_| format!("`{}` in `{}` is not a number", shown(v), shown(text)))?;
    if !(value.is_finite() && value.abs() <= MAX_PARAM) {
        return Err(format!(
            "`{}`: the value must be finite and at most {MAX_PARAM:e} in magnitude",
            shown(text)
        ));
    }
    let name = n.trim();
    if name.is_empty() {
        return Err(format!("`{}`: the name is empty", shown(text)));
    }
    Ok((name.to_owned(), value))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_state_their_range() {
        let p = count(1, 10);
        assert_eq!(p("3"), Ok(3));
        for bad in [
            "0",
            "-1",
            "11",
            "1e3",
            "NaN",
            "18446744073709551615",
            "",
            "3.0",
        ] {
            let e = p(bad).unwrap_err();
            assert!(e.contains("from 1 to 10"), "{bad}: {e}");
        }
        let long = "9".repeat(100_000);
        assert!(p(&long).unwrap_err().len() < 200);
    }

    #[test]
    fn reals_state_their_range() {
        let p = real(0.0, Low::Open, 100.0, "s");
        assert_eq!(p("2.5"), Ok(2.5));
        for bad in ["0", "-1", "NaN", "inf", "1e308", "x"] {
            let e = p(bad).unwrap_err();
            assert!(e.contains("(0, 100] s"), "{bad}: {e}");
        }
        assert_eq!(real(0.0, Low::Closed, 1.0, "")("0"), Ok(0.0));
        assert!(rate("1").is_err() && rate("-0.1").is_err() && rate("NaN").is_err());
        assert_eq!(rate("0.25"), Ok(0.25));
    }

    #[test]
    fn overrides_are_checked() {
        assert_eq!(name_value("tau=8"), Ok(("tau".into(), 8.0)));
        for bad in ["tau", "tau=x", "tau=NaN", "tau=1e308", "=1", "tau=inf"] {
            assert!(name_value(bad).is_err(), "{bad}");
        }
    }
}
