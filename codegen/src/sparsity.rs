//! The structural sparsity of the RK4 recursion with sensitivities, found at codegen time.
//!
//! The fused RK4 kernel, the tangent kernel and the Hessian congruence only compute the
//! entries that can be non-zero for some value of `x`, `u`, `p` and the step: this module
//! derives those sets from the structural non-zeros of `∂f/∂x` and `∂f/∂u` (a least fixed
//! point over the stages and substeps). It is analysis, not emission: the emitters read its
//! results.

use crate::lower::{Lowered, Target};

/// The inert states of a lowered model: those no derivative depends on, i.e. whose column of
/// `∂f/∂x` is structurally zero.
pub(crate) fn inert_states(low: &Lowered, nx: usize) -> Vec<bool> {
    (0..nx)
        .map(|j| {
            !low.dynamics_jacobian
                .roots
                .iter()
                .any(|(t, _)| matches!(*t, Target::Jx(_, m) if m == j))
        })
        .collect()
}

/// [`tangent_columns`] of a lowered model (`nx` states, `nu` inputs), from the structural
/// non-zeros of its `dynamics_jacobian` kernel.
pub(crate) fn tangent_columns_of(low: &Lowered, nx: usize, nu: usize) -> TangentColumns {
    let mut fx = vec![Vec::new(); nx];
    let mut fu = vec![Vec::new(); nx];
    for (t, _) in &low.dynamics_jacobian.roots {
        match *t {
            Target::Jx(i, m) => fx[i].push(m),
            Target::Ju(i, l) => fu[i].push(l),
            _ => {}
        }
    }
    tangent_columns(&inert_states(low, nx), nu, &fx, &fu)
}

/// The sensitivity columns of the fused RK4 kernel and where its rows can be non-zero.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct TangentColumns {
    /// Compact column of each state; `None` for an inert state (its column stays `e_j`).
    pub col_x: Vec<Option<usize>>,
    /// Compact column of each input (after the non-inert states).
    pub col_u: Vec<usize>,
    /// Number of compact columns.
    pub nc: usize,
    /// `s[i][c]`: row `i` of the accumulated sensitivity `S`, hence of every stage tangent,
    /// can be non-zero in compact column `c`.
    pub s: Vec<Vec<bool>>,
    /// `d[i][c]`: row `i` of a stage derivative `f_x T + f_u` can be non-zero in column `c`.
    pub d: Vec<Vec<bool>>,
}

/// The column sets of the stage tangents of RK4 with sensitivities, from the structural
/// non-zeros of `∂f/∂x` (`fx[i]`: the states row `i` depends on) and `∂f/∂u` (`fu[i]`: the
/// inputs). `S` starts as `[I | 0]`; a stage derivative's row `i` is
/// `Σ_{m ∈ fx[i]} f_x[i][m] T[m] + f_u[i]`, so it can be non-zero where some `T[m]` or `f_u[i]`
/// can; a stage tangent `S + c·d` and the next substep's `S + h/6 Σ w d` are non-zero where
/// `S` or a `d` is. Iterated to the least fixed point, the sets hold at every stage of every
/// substep, whatever their number (the kernel's `n` is a runtime value), and are exact for the
/// structure: a column left out is zero for every value of `x`, `u`, `p` and `h`.
pub(crate) fn tangent_columns(
    inert: &[bool],
    nu: usize,
    fx: &[Vec<usize>],
    fu: &[Vec<usize>],
) -> TangentColumns {
    let nx = inert.len();
    let mut col_x = vec![None; nx];
    let mut nc = 0usize;
    for j in 0..nx {
        if !inert[j] {
            col_x[j] = Some(nc);
            nc += 1;
        }
    }
    let col_u: Vec<usize> = (0..nu).map(|l| nc + l).collect();
    nc += nu;
    let mut s: Vec<Vec<bool>> = (0..nx)
        .map(|i| (0..nc).map(|c| col_x[i] == Some(c)).collect())
        .collect();
    let derivative = |s: &[Vec<bool>], i: usize| -> Vec<bool> {
        (0..nc)
            .map(|c| fx[i].iter().any(|&m| s[m][c]) || fu[i].iter().any(|&l| col_u[l] == c))
            .collect()
    };
    loop {
        let mut changed = false;
        for i in 0..nx {
            for (c, nz) in derivative(&s, i).into_iter().enumerate() {
                if nz && !s[i][c] {
                    s[i][c] = true;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    let d = (0..nx).map(|i| derivative(&s, i)).collect();
    TangentColumns {
        col_x,
        col_u,
        nc,
        s,
        d,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two decoupled subsystems (`v` driven by `w1`; `th`, `om` by `w2`) and an inert `x`
    /// reading both, like the fish's kinematics; the coefficient of `om` in `der v` is a
    /// difference of two constants.
    fn lowered(m_y: &str) -> Lowered {
        let src = format!(
            "model cols;\n\
             const M_x = 3.0;\n\
             const M_y = {m_y};\n\
             param k = 0.5;\n\
             state x;\n\
             state v;\n\
             state th;\n\
             state om;\n\
             input w1 in -1.0..=1.0;\n\
             input w2 in -1.0..=1.0;\n\
             der x = v * th;\n\
             der v = -k * v + (M_y - M_x) * om + w1;\n\
             der th = om;\n\
             der om = -om + w2;\n\
             output y = x;\n\
             horizon {{ N = 3, dt = 0.1, Tc = 1, integrator = rk4, substeps = 1 }}\n\
             mode only {{ outputs {{ y: 1.0 }} inputs {{ w1: 0.1, w2: 0.1 }} }}\n\
             controller c {{ modes only; }}\n"
        );
        let spec = tsov_model_spec::parse_str(&src, "cols.nmpc").unwrap_or_else(|e| panic!("{e}"));
        crate::lower::lower(&spec, true)
    }

    /// The columns (compact indices) set in each row.
    fn sets(rows: &[Vec<bool>]) -> Vec<Vec<usize>> {
        rows.iter()
            .map(|r| (0..r.len()).filter(|&c| r[c]).collect())
            .collect()
    }

    #[test]
    fn tangent_columns_follow_the_dependencies_to_a_fixed_point() {
        // M_x = M_y: `v` does not see `om`. Compact columns: v 0, th 1, om 2, w1 3, w2 4
        // (`x` is inert).
        let tc = tangent_columns_of(&lowered("3.0"), 4, 2);
        assert_eq!(tc.col_x, vec![None, Some(0), Some(1), Some(2)]);
        assert_eq!((tc.col_u.clone(), tc.nc), (vec![3, 4], 5));
        // v ← (v, w1); th ← om ← (om, w2): each subsystem's rows only in its own columns;
        // x reads both.
        assert_eq!(
            sets(&tc.s),
            vec![vec![0, 1, 2, 3, 4], vec![0, 3], vec![1, 2, 4], vec![2, 4]]
        );
        // A stage derivative's row reaches its dependencies' columns only: `th`'s never its
        // own identity column (no derivative of `th` depends on `th`).
        assert_eq!(
            sets(&tc.d),
            vec![vec![0, 1, 2, 3, 4], vec![0, 3], vec![2, 4], vec![2, 4]]
        );
    }

    #[test]
    fn a_coupling_adds_the_columns_it_carries() {
        // M_y ≠ M_x: `v` now depends on `om`, hence on `om`'s columns.
        let tc = tangent_columns_of(&lowered("2.0"), 4, 2);
        assert_eq!(
            sets(&tc.s),
            vec![
                vec![0, 1, 2, 3, 4],
                vec![0, 2, 3, 4],
                vec![1, 2, 4],
                vec![2, 4]
            ]
        );
        assert_eq!(
            sets(&tc.d),
            vec![
                vec![0, 1, 2, 3, 4],
                vec![0, 2, 3, 4],
                vec![2, 4],
                vec![2, 4]
            ]
        );
    }

    #[test]
    fn columns_reached_only_through_a_chain_need_the_fixed_point() {
        // a ← b ← c ← w: one pass in row order (a, b, c) misses `a`'s dependence on `w`.
        let inert = [false, false, false];
        let fx = vec![vec![1], vec![2], vec![2]];
        let fu = vec![vec![], vec![], vec![0]];
        let tc = tangent_columns(&inert, 1, &fx, &fu);
        assert_eq!(
            sets(&tc.s),
            vec![vec![0, 1, 2, 3], vec![1, 2, 3], vec![2, 3]]
        );
        assert_eq!(sets(&tc.d), vec![vec![1, 2, 3], vec![2, 3], vec![2, 3]]);
    }
}
