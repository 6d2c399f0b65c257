//! C identifiers for the spec's names.
//!
//! Every name of the spec is a Rust identifier; in the header it becomes an upper-case enum
//! constant `TSOV_<MODEL>_<GROUP>_<NAME>` (`TSOV_ROBOTIC_FISH_STATE_PSI`). Names that differ
//! only in case within a group (`m` and `M`) would collide: each of them then gets its
//! position in the group as a suffix (`..._PARAM_M_0`, `..._PARAM_M_3`), so the mapping is
//! deterministic and every constant stays distinct. Only ASCII names can be C identifiers
//! in every compiler: others are an error.

use crate::CApiError;

/// The upper-case form of `name`, or an error naming `what` if it is not ASCII.
pub fn upper(name: &str, what: &str) -> Result<String, CApiError> {
    check_ascii(name, what)?;
    Ok(name.to_ascii_uppercase())
}

/// `name` as it is, checked to be a C identifier (ASCII letters, digits and `_`, not starting
/// with a digit; Rust raw identifiers `r#x` lose their `r#`).
pub fn check_ascii(name: &str, what: &str) -> Result<(), CApiError> {
    let ok = !name.is_empty()
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !name.starts_with(|c: char| c.is_ascii_digit());
    if ok {
        Ok(())
    } else {
        Err(CApiError::Name(format!(
            "{what} `{name}` is not a C identifier (only ASCII letters, digits and `_`)"
        )))
    }
}

/// One group of names (states, inputs, ...) as C constants: `(name, upper-case suffix)`.
pub fn group(names: &[&str], what: &str) -> Result<Vec<(String, String)>, CApiError> {
    let names: Vec<&str> = names
        .iter()
        .map(|n| n.strip_prefix("r#").unwrap_or(n))
        .collect();
    let uppers = names
        .iter()
        .map(|n| upper(n, what))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(names
        .iter()
        .zip(&uppers)
        .enumerate()
        .map(|(i, (name, up))| {
            let clash = uppers.iter().filter(|u| *u == up).count() > 1;
            let c = if clash {
                format!("{up}_{i}")
            } else {
                up.clone()
            };
            ((*name).to_string(), c)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_become_upper_case_constants() {
        let g = group(&["x", "psi", "u1"], "state").unwrap();
        let c: Vec<&str> = g.iter().map(|(_, c)| c.as_str()).collect();
        assert_eq!(c, ["X", "PSI", "U1"]);
    }

    #[test]
    fn case_collisions_get_their_position() {
        let g = group(&["m", "k", "M"], "param").unwrap();
        let c: Vec<&str> = g.iter().map(|(_, c)| c.as_str()).collect();
        assert_eq!(c, ["M_0", "K", "M_2"]);
    }

    #[test]
    fn non_ascii_names_are_refused() {
        let e = group(&["θ"], "state").unwrap_err().to_string();
        assert_eq!(
            e,
            "error: state `θ` is not a C identifier (only ASCII letters, digits and `_`)"
        );
    }

    #[test]
    fn raw_identifiers_lose_their_prefix() {
        let g = group(&["r#type"], "param").unwrap();
        assert_eq!(g[0], ("type".to_string(), "TYPE".to_string()));
    }
}
