//! The condensing kernels: one stage's `S ← A S`, its weighted residual rows and their
//! rank update of the Gauss–Newton Hessian, each on the first `W` (live) columns with `W` a
//! const, so that the loops are unrolled and vectorised and the early stages (few moves used
//! yet) are not charged the full width.
// Every index is a loop counter below the const `W`, which the callers keep at most `NW`.
#![allow(clippy::indexing_slicing)]
#![allow(clippy::needless_range_loop)]

/// `sn_i[..W] = Σ_l a_il s_l[..W]` for every row `i`: the product `A S` on the first `W`
/// columns, each row summed in a local (registers) and stored once. Columns `W..` of `sn` are
/// left as they are: the caller keeps them zero (`W` is the live column count, which never
/// decreases, and both buffers start zero).
///
/// The column of `A` along an inert state `l` (`inert[l]`) is exactly `e_l`, so it is not
/// read: row `l` adds `s_l` (`1 · p` is `p`), the other rows nothing (the zero test would skip
/// them). The host passes [`Model::INERT_STATES`](crate::Model::INERT_STATES) (a constant, so
/// the tests fold away); the firmware (`compact-solver`) passes all `false`, which folds to
/// the plain product over every column, in less flash. The values are the same either way.
#[inline(always)]
pub(super) fn condense<const W: usize, const NX: usize, const NW: usize>(
    a: &[[f64; NX]; NX],
    inert: &[bool; NX],
    s: &[[f64; NW]; NX],
    sn: &mut [[f64; NW]; NX],
) {
    for (i, (a_i, sn_i)) in a.iter().zip(sn.iter_mut()).enumerate() {
        let mut acc = [0.0; W];
        for (l, ((&al, s_l), &fixed)) in a_i.iter().zip(s).zip(inert).enumerate() {
            let Some(p) = s_l.first_chunk::<W>() else {
                continue;
            };
            if fixed {
                if l == i {
                    for c in 0..W {
                        acc[c] += p[c];
                    }
                }
                continue;
            }
            if al != 0.0 {
                for c in 0..W {
                    acc[c] += al * p[c];
                }
            }
        }
        if let Some(dst) = sn_i.first_chunk_mut::<W>() {
            *dst = acc;
        }
    }
}

/// One weighted output's residual row `J_i = jy_i S` on the first `W` columns (the live ones)
/// into `row`, `2 w_i J_i` into `scaled`, and the gradient term `grad += 2 w_i y_i J_i`
/// there. Columns `W..` of `row` and `scaled` stay as they are (zero: earlier stages have no
/// more live columns), and the gradient's would only add `gy · 0` (+0 to a sum from +0: no
/// change).
#[inline(always)]
pub(super) fn weighted_row<const W: usize, const NX: usize, const NW: usize>(
    jy_i: &[f64; NX],
    s: &[[f64; NW]; NX],
    two_w: f64,
    gy: f64,
    grad: &mut [f64; NW],
    row: &mut [f64; NW],
    scaled: &mut [f64; NW],
) {
    let mut acc = [0.0; W];
    for (&d, s_l) in jy_i.iter().zip(s) {
        let Some(p) = s_l.first_chunk::<W>() else {
            continue;
        };
        if d != 0.0 {
            for c in 0..W {
                acc[c] += d * p[c];
            }
        }
    }
    if let (Some(g), Some(r), Some(sr)) = (
        grad.first_chunk_mut::<W>(),
        row.first_chunk_mut::<W>(),
        scaled.first_chunk_mut::<W>(),
    ) {
        for c in 0..W {
            g[c] += gy * acc[c];
        }
        *r = acc;
        for c in 0..W {
            sr[c] = two_w * acc[c];
        }
    }
}

/// `h += Σ_i scaled_i[a] rows_i[..W]` with `scaled_i = 2 w_i rows_i` (one row of the
/// Gauss–Newton Hessian, on its first `W` columns): the row is held in a local and every
/// weighted output adds to it in output order, two outputs per trip. `W` is a const so the
/// update is unrolled and vectorised.
///
/// No output is skipped where its `scaled_i[a]` is 0: its products are ±0, and an entry of `H`
/// (a sum from +0) is never -0, so adding them changes no value (finite rows); the zero test
/// cost more than the rare skip saved.
#[inline(always)]
pub(super) fn rank_update<const W: usize, const NW: usize>(
    h: &mut [f64; W],
    rows: &[[f64; NW]],
    scaled: &[[f64; NW]],
    a: usize,
) {
    let mut acc = *h;
    let whole = rows.len() - rows.len() % 2;
    let (rows2, rows1) = rows.split_at(whole.min(rows.len()));
    let (scaled2, scaled1) = scaled.split_at(whole.min(scaled.len()));
    for (r, s) in rows2.chunks_exact(2).zip(scaled2.chunks_exact(2)) {
        let ([r0, r1], [s0, s1]) = (r, s) else {
            continue;
        };
        let (Some(&ra0), Some(&ra1), Some(p0), Some(p1)) = (
            s0.get(a),
            s1.get(a),
            r0.first_chunk::<W>(),
            r1.first_chunk::<W>(),
        ) else {
            continue;
        };
        for b in 0..W {
            acc[b] += ra0 * p0[b];
            acc[b] += ra1 * p1[b];
        }
    }
    for (r, s) in rows1.iter().zip(scaled1) {
        let (Some(&ra), Some(p)) = (s.get(a), r.first_chunk::<W>()) else {
            continue;
        };
        for b in 0..W {
            acc[b] += ra * p[b];
        }
    }
    *h = acc;
}
