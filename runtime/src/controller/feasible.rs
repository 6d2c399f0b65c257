//! Keeping the controls inside the input box and the spec's hard linear input constraints:
//! every move the controller stores or returns passes through here, so the returned input is
//! feasible whatever the solver status.
// The one index, `i % NU` into the `NU` bounds, is in range.
#![allow(clippy::indexing_slicing)]

use crate::model::InputConstraintInfo;

/// Clamps every move of `w` into the input bounds; NaN becomes the bound-clamped zero.
pub(super) fn clamp_moves<const NU: usize, const NW: usize>(
    w: &mut [f64; NW],
    lo: &[f64; NU],
    hi: &[f64; NU],
) {
    for (i, v) in w.iter_mut().enumerate() {
        let j = i % NU;
        *v = clamp_input(*v, lo[j], hi[j]);
    }
}

/// `v` clamped into `[lo, hi]`; NaN maps to the point of `[lo, hi]` nearest zero (the
/// documented safe input).
fn clamp_input(v: f64, lo: f64, hi: f64) -> f64 {
    let v = if v.is_nan() { 0.0 } else { v };
    // `max` then `min` (not `clamp`, which panics on lo > hi or NaN bounds).
    v.max(lo).min(hi)
}

/// Makes one move `u` satisfy the input box and every hard linear input constraint, moving it
/// as little as the constraints allow. The QP enforces the constraints only to its
/// feasibility tolerance and the line search clamps into the box, so a returned move could
/// otherwise violate a constraint by rounding. Each sweep projects onto every violated
/// half-space (aiming a few ulp inside, so that the re-evaluated row holds in floating point)
/// and clamps back into the box; a move that is still infeasible after the sweeps becomes the
/// safe input (the point of the box nearest zero, feasible by validation of the spec).
pub(super) fn make_feasible<const NU: usize>(
    u: &mut [f64; NU],
    lo: &[f64; NU],
    hi: &[f64; NU],
    rows: &[InputConstraintInfo<NU>],
) {
    let clamp = |u: &mut [f64; NU]| {
        for ((v, &l), &h) in u.iter_mut().zip(lo).zip(hi) {
            *v = clamp_input(*v, l, h);
        }
    };
    clamp(u);
    if rows.is_empty() {
        return;
    }
    let value = |c: &InputConstraintInfo<NU>, u: &[f64; NU]| -> f64 {
        c.coeffs.iter().zip(u.iter()).map(|(a, v)| a * v).sum()
    };
    let holds = |u: &[f64; NU]| {
        rows.iter().all(|c| {
            let v = value(c, u);
            c.lo <= v && v <= c.hi
        })
    };
    for _ in 0..8 {
        if holds(u) {
            return;
        }
        for c in rows {
            let v = value(c, u);
            let norm2: f64 = c.coeffs.iter().map(|a| a * a).sum();
            if norm2.is_nan() || norm2 <= 0.0 {
                continue;
            }
            let scale: f64 = c
                .coeffs
                .iter()
                .zip(u.iter())
                .map(|(a, x)| (a * x).abs())
                .sum();
            let margin = 8.0 * f64::EPSILON * (scale + c.lo.abs().min(c.hi.abs()).min(1e300));
            let target = if v < c.lo {
                if c.lo + margin <= c.hi {
                    c.lo + margin
                } else {
                    c.lo
                }
            } else if v > c.hi {
                if c.hi - margin >= c.lo {
                    c.hi - margin
                } else {
                    c.hi
                }
            } else {
                continue;
            };
            let t = (target - v) / norm2;
            for (x, a) in u.iter_mut().zip(&c.coeffs) {
                *x += t * a;
            }
        }
        clamp(u);
    }
    if !holds(u) {
        *u = [0.0; NU];
        clamp(u);
    }
}
