//! Upper-case identifiers for names that Rust wants upper-case (constants, and the index
//! constants `state::X`, `mode::STAGE1`, ...), kept apart when names differ only in case.
//!
//! The rule, deterministic and independent of everything but the names and their order:
//! a name already written in upper case keeps itself; every other name becomes its
//! upper-case form, or, when that identifier is taken (by an upper-case name, an earlier
//! name, a generated item or a local binding), the first free of `UPPER_1`, `UPPER_2`, ...
//! in spec order. So constants `M` and `m` become `M` and `M_1`, whichever comes first.

use std::collections::BTreeSet;

/// The upper-case identifier of each of `names` (in order), none in `taken` and no two
/// equal.
pub(crate) fn mangle_upper(names: &[&str], taken: &BTreeSet<String>) -> Vec<String> {
    let mut used = taken.clone();
    let mut out: Vec<Option<String>> = vec![None; names.len()];
    for (slot, n) in out.iter_mut().zip(names) {
        if n.to_uppercase() == *n && !used.contains(*n) {
            used.insert(n.to_string());
            *slot = Some(n.to_string());
        }
    }
    for (slot, n) in out.iter_mut().zip(names) {
        if slot.is_some() {
            continue;
        }
        let u = n.to_uppercase();
        let mut pick = u.clone();
        let mut k = 1usize;
        while used.contains(&pick) {
            pick = format!("{u}_{k}");
            k += 1;
        }
        used.insert(pick.clone());
        *slot = Some(pick);
    }
    out.into_iter().map(Option::unwrap_or_default).collect()
}

#[cfg(test)]
mod tests {
    use super::mangle_upper;
    use std::collections::BTreeSet;

    fn m(names: &[&str], taken: &[&str]) -> Vec<String> {
        let t: BTreeSet<String> = taken.iter().map(|s| s.to_string()).collect();
        mangle_upper(names, &t)
    }

    #[test]
    fn distinct_names_are_upper_cased() {
        assert_eq!(m(&["g", "l_p", "K_x"], &[]), ["G", "L_P", "K_X"]);
    }

    #[test]
    fn the_upper_case_name_keeps_itself_in_either_order() {
        assert_eq!(m(&["M", "m"], &[]), ["M", "M_1"]);
        assert_eq!(m(&["m", "M"], &[]), ["M_1", "M"]);
        assert_eq!(m(&["m", "M", "m_1"], &[]), ["M_1", "M", "M_1_1"]);
        assert_eq!(m(&["ab", "aB", "Ab"], &[]), ["AB", "AB_1", "AB_2"]);
    }

    #[test]
    fn taken_identifiers_are_avoided() {
        assert_eq!(m(&["n", "N"], &["N"]), ["N_1", "N_2"]);
        assert_eq!(m(&["m"], &["M", "M_1"]), ["M_2"]);
    }
}
