//! The `horizon { N, dt, Tc, integrator, substeps }` item.

use super::{Res, Validator};
use crate::error::suggestion;
use crate::limits::{MAX_N, MAX_SUBSTEPS, MAX_TC};
use crate::parse::{AExpr, AstFile, Item, Name};
use crate::spec::{Horizon, IntegratorKind, Pos};

impl Validator<'_> {
    /// The one horizon, every key given once (`model_pos` places the error when it is missing).
    /// Returns the horizon and the position of its `horizon` keyword.
    pub(super) fn horizon(&self, ast: &AstFile, model_pos: Pos) -> Res<(Horizon, Pos)> {
        const KEYS: [&str; 5] = ["N", "dt", "Tc", "integrator", "substeps"];
        let mut found: Option<(&Vec<(Name, AExpr)>, Pos)> = None;
        for it in &ast.items {
            if let Item::Horizon(entries, pos) = &it.item {
                if let Some((_, p)) = found {
                    return Err(self.err(
                        *pos,
                        format!("duplicate `horizon` (first at {})", self.loc(p, *pos)),
                    ));
                }
                found = Some((entries, *pos));
            }
        }
        let Some((entries, hpos)) = found else {
            return Err(self.err(
                model_pos,
                "missing `horizon { N = .., dt = .., Tc = .., integrator = rk4, substeps = .. }`",
            ));
        };
        let mut vals: [Option<&AExpr>; 5] = [None; 5];
        for (k, e) in entries {
            let Some(slot) = KEYS.iter().position(|key| *key == k.s) else {
                let hint = match suggestion(&k.s, KEYS) {
                    h if h.is_empty() => {
                        "; expected `N`, `dt`, `Tc`, `integrator` or `substeps`".to_string()
                    }
                    h => h,
                };
                return Err(self.err(k.pos, format!("unknown horizon key `{}`{hint}", k.s)));
            };
            if vals[slot].is_some() {
                return Err(self.err(k.pos, format!("duplicate horizon key `{}`", k.s)));
            }
            vals[slot] = Some(e);
        }
        if let Some(i) = vals.iter().position(Option::is_none) {
            return Err(self.err(hpos, format!("horizon is missing `{}`", KEYS[i])));
        }
        let get = |i: usize| vals[i].ok_or_else(|| self.err(hpos, "horizon is incomplete"));
        let int = |i: usize, max: usize| -> Res<usize> {
            let e = get(i)?;
            let v = self.const_value(e, &format!("horizon `{}`", KEYS[i]))?;
            if v.fract() != 0.0 || v < 0.0 {
                return Err(self.err(
                    e.pos(),
                    format!(
                        "horizon `{}` must be a non-negative integer, found {v:?}",
                        KEYS[i]
                    ),
                ));
            }
            if v > max as f64 {
                return Err(self.err(
                    e.pos(),
                    format!("horizon `{}` is {v}, above the limit of {max}", KEYS[i]),
                ));
            }
            Ok(v as usize)
        };
        let n = int(0, MAX_N)?;
        if n == 0 {
            return Err(self.err(get(0)?.pos(), "horizon `N` must be at least 1"));
        }
        let dt_e = get(1)?;
        let dt = self.const_value(dt_e, "horizon `dt`")?;
        if dt <= 0.0 {
            return Err(self.err(
                dt_e.pos(),
                format!("horizon `dt` must be positive, found {dt}"),
            ));
        }
        let tc = int(2, MAX_TC)?;
        if tc == 0 || tc > n {
            return Err(self.err(
                get(2)?.pos(),
                format!("horizon `Tc` must be between 1 and N = {n}, found {tc}"),
            ));
        }
        let integ = get(3)?;
        let integrator = match integ {
            AExpr::Name(k) if k.s == "rk4" => IntegratorKind::Rk4,
            AExpr::Name(k) => {
                return Err(self.err(
                    k.pos,
                    format!(
                        "unknown integrator `{}`{}",
                        k.s,
                        match suggestion(&k.s, ["rk4"]) {
                            s if s.is_empty() => "; expected `rk4`".to_string(),
                            s => s,
                        }
                    ),
                ));
            }
            other => {
                return Err(self.err(other.pos(), "horizon `integrator` must be a name: `rk4`"));
            }
        };
        let substeps = int(4, MAX_SUBSTEPS)?;
        if substeps == 0 {
            return Err(self.err(get(4)?.pos(), "horizon `substeps` must be at least 1"));
        }
        Ok((
            Horizon {
                n,
                dt,
                tc,
                integrator,
                substeps,
            },
            hpos,
        ))
    }
}
