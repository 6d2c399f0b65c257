//! The model trait every generated controller implements.
//!
//! Dimensions are const generics so the solver's workspace is plain fixed-size arrays:
//! `NX` states, `NU` inputs, `NP` runtime parameters, `NY` outputs (error states), `NH`
//! path constraints. Everything here is evaluated on the hot path, so every method writes into
//! caller-owned arrays and returns nothing.
//!
//! Matrices are row-major nested arrays: `jx[i][j] = ∂f_i/∂x_j`.
//! Jacobian kernels write only their structural non-zeros: the caller passes a matrix that is
//! zero, or was last written by the same kernel (the sparsity pattern is fixed), and the
//! structural zeros stay zero.

/// A soft or hard path constraint `lo <= h(x, p) <= hi`, evaluated at stages `k = 1..=N`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstraintInfo {
    /// The constraint's name in the spec.
    pub name: &'static str,
    /// Lower bound (`f64::NEG_INFINITY` when absent).
    pub lo: f64,
    /// Upper bound (`f64::INFINITY` when absent).
    pub hi: f64,
    /// `None` for a hard constraint; for a soft one the penalty `l1 * s + l2 * s²` on the
    /// violation `s >= 0`.
    pub soft: Option<SoftPenalty>,
}

/// A hard linear input constraint `lo <= Σ_j coeffs[j] u_j <= hi`, enforced on every free
/// move (the spec's `constraint` items that depend on inputs only). The controller keeps every
/// move it returns inside it; the safe input (the point of the input box nearest zero)
/// satisfies it by validation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputConstraintInfo<const NU: usize> {
    /// The constraint's name in the spec.
    pub name: &'static str,
    /// The constant coefficient of each input.
    pub coeffs: [f64; NU],
    /// Lower bound (`f64::NEG_INFINITY` when absent).
    pub lo: f64,
    /// Upper bound (`f64::INFINITY` when absent).
    pub hi: f64,
}

/// The penalty of a soft constraint on its violation `s >= 0`: `l1 * s + l2 * s²`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoftPenalty {
    /// Linear (exact-penalty) weight.
    pub l1: f64,
    /// Quadratic weight.
    pub l2: f64,
}

/// A controller declared in the spec: a set of modes, the one it starts in, and its switches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerInfo {
    /// The controller's name in the spec (`tsov`, `hov`, ...).
    pub name: &'static str,
    /// Index of the mode it starts in (into `Model::MODE_NAMES`).
    pub initial_mode: usize,
}

/// The integrator named by the spec's horizon.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integrator {
    /// Classical fourth-order Runge–Kutta.
    Rk4,
}

/// A model generated from a spec: dynamics, outputs, constraints, their Jacobians, costs per
/// mode and the mode switches. Implemented by a zero-sized type per spec in `tsov-generated`.
pub trait Model<const NX: usize, const NU: usize, const NP: usize, const NY: usize, const NH: usize>
{
    /// Spec name (`robotic_fish`).
    const NAME: &'static str;
    /// State names in order.
    const STATE_NAMES: [&'static str; NX];
    /// Input names in order.
    const INPUT_NAMES: [&'static str; NU];
    /// Parameter names in order.
    const PARAM_NAMES: [&'static str; NP];
    /// Output names in order.
    const OUTPUT_NAMES: [&'static str; NY];
    /// Parameter defaults from the spec.
    const DEFAULT_PARAMS: [f64; NP];
    /// Input lower bounds.
    const U_LO: [f64; NU];
    /// Input upper bounds.
    const U_HI: [f64; NU];
    /// Path constraints, one per row of `constraints`.
    const CONSTRAINTS: [ConstraintInfo; NH];
    /// Hard linear input constraints, each a QP row on every free move (so the controller's
    /// `NG` has `TC * INPUT_CONSTRAINTS.len()` rows more). Default: none.
    const INPUT_CONSTRAINTS: &'static [InputConstraintInfo<NU>] = &[];
    /// Number of prediction intervals `N`.
    const N: usize;
    /// Number of free control moves `Tc` (inputs `k >= Tc - 1` equal move `Tc - 1`).
    const TC: usize;
    /// Length of one prediction interval (s); also the control period.
    const DT: f64;
    /// Integrator.
    const INTEGRATOR: Integrator;
    /// Integrator substeps per interval.
    const SUBSTEPS: usize;
    /// Mode names (index = mode id).
    const MODE_NAMES: &'static [&'static str];
    /// Controllers declared in the spec; the first is the default.
    const CONTROLLERS: &'static [ControllerInfo];
    /// The value `Controller::set_target` takes: `[f64; NT]`, one entry per target parameter
    /// (`[f64; 0]` when the spec declares no target), so that a call with the wrong number of
    /// values does not compile.
    type Target: AsRef<[f64]>;
    /// Indices of the target parameters, in the order the spec's `target A, B, ...;` names
    /// them (empty when it declares none); as long as [`Model::Target`].
    const TARGET: &'static [usize];
    /// States no derivative depends on (`∂f/∂x_j` structurally zero for every row): the
    /// fish's positions. Their sensitivity columns `∂x_s/∂x_j` are exactly the unit vectors
    /// `e_j` for any RK map, so the integrator does not propagate them. Generated models
    /// derive this from the Jacobian's sparsity; the default (`false`) propagates every
    /// column.
    const INERT_STATES: [bool; NX] = [false; NX];

    /// `xdot = f(x, u, p)`.
    fn dynamics(&self, x: &[f64; NX], u: &[f64; NU], p: &[f64; NP], xdot: &mut [f64; NX]);

    /// `xdot = f(x, u, p)`, `jx = ∂f/∂x`, `ju = ∂f/∂u` (structural non-zeros only).
    fn dynamics_jacobian(
        &self,
        x: &[f64; NX],
        u: &[f64; NU],
        p: &[f64; NP],
        xdot: &mut [f64; NX],
        jx: &mut [[f64; NX]; NX],
        ju: &mut [[f64; NU]; NX],
    );

    /// `xdot = f(x, u, p)` and its forward-mode tangents along the columns of `ta`, `tb`:
    /// `da = ∂f/∂x · ta`, `db = ∂f/∂x · tb + ∂f/∂u` (`ta`, `tb`: the stage state's
    /// sensitivities to the interval's initial state and input; `da`, `db`: the stage
    /// derivative's). This is the inner product of RK4 with sensitivities; generated models
    /// emit it as straight-line code over the Jacobian's structural non-zeros. The columns of
    /// `ta` along [`Model::INERT_STATES`] are the unit vectors `e_j` (as the RK4 recursion
    /// gives them), so the implementation may write those columns of `da` as zero without
    /// reading them. The default calls [`Model::dynamics_jacobian`] and multiplies densely
    /// (skipping zeros).
    #[allow(clippy::too_many_arguments)]
    fn dynamics_tangent(
        &self,
        x: &[f64; NX],
        u: &[f64; NU],
        p: &[f64; NP],
        xdot: &mut [f64; NX],
        ta: &[[f64; NX]; NX],
        tb: &[[f64; NU]; NX],
        da: &mut [[f64; NX]; NX],
        db: &mut [[f64; NU]; NX],
    ) {
        let mut jx = [[0.0; NX]; NX];
        let mut ju = [[0.0; NU]; NX];
        self.dynamics_jacobian(x, u, p, xdot, &mut jx, &mut ju);
        for ((jx_i, ju_i), (da_i, db_i)) in jx.iter().zip(&ju).zip(da.iter_mut().zip(db.iter_mut()))
        {
            *da_i = [0.0; NX];
            *db_i = *ju_i;
            for (&f, (ta_m, tb_m)) in jx_i.iter().zip(ta.iter().zip(tb)) {
                if f != 0.0 {
                    for (d, t) in da_i.iter_mut().zip(ta_m) {
                        *d += f * t;
                    }
                    for (d, t) in db_i.iter_mut().zip(tb_m) {
                        *d += f * t;
                    }
                }
            }
        }
    }

    /// `n` classical RK4 substeps of length `h` from `x` with `u` held (`x` ends at the
    /// interval's end), and `a = ∂x⁺/∂x`, `b = ∂x⁺/∂u` of the whole map (the discrete RK4
    /// map's exact derivative; `a`, `b` on entry are ignored). The linearisation's inner
    /// loop: generated models emit it as one fused kernel per model (each stage's tape,
    /// tangent over the structural non-zeros, stage update and RK4 weighting in straight
    /// line over the sensitivity columns that are not inert), equal to the default to
    /// rounding. The default is
    /// [`rk4_sensitivities_generic`](crate::integrator::rk4_sensitivities_generic) over
    /// [`Model::dynamics_tangent`].
    #[allow(clippy::too_many_arguments)]
    fn rk4_sensitivities(
        &self,
        x: &mut [f64; NX],
        u: &[f64; NU],
        p: &[f64; NP],
        h: f64,
        n: usize,
        a: &mut [[f64; NX]; NX],
        b: &mut [[f64; NU]; NX],
    ) {
        crate::integrator::rk4_sensitivities_generic(self, x, u, p, h, n, a, b);
    }

    /// `y = g(x, p)`: the error outputs that the cost weighs.
    fn outputs(&self, x: &[f64; NX], p: &[f64; NP], y: &mut [f64; NY]);

    /// `y = g(x, p)` and `jy = ∂g/∂x` (structural non-zeros only).
    fn outputs_jacobian(
        &self,
        x: &[f64; NX],
        p: &[f64; NP],
        y: &mut [f64; NY],
        jy: &mut [[f64; NX]; NY],
    );

    /// `y` and `jy = ∂g/∂x` of (at least) the outputs `mode` weighs, stage or terminal, for
    /// the linearisation: the rows of outputs `mode` gives no weight may be left as they were
    /// (the caller skips them). Outputs that are only reported or read by the supervisor (an
    /// `atan2` heading, a distance) then cost nothing on the hot path; generated models emit
    /// one kernel per distinct set of weighted outputs. The default computes every output.
    fn cost_outputs_jacobian(
        &self,
        mode: usize,
        x: &[f64; NX],
        p: &[f64; NP],
        y: &mut [f64; NY],
        jy: &mut [[f64; NX]; NY],
    ) {
        let _ = mode;
        self.outputs_jacobian(x, p, y, jy);
    }

    /// `h = h(x, p)`: path-constraint expressions (bounds in `CONSTRAINTS`).
    fn constraints(&self, x: &[f64; NX], p: &[f64; NP], h: &mut [f64; NH]);

    /// `h = h(x, p)` and `jh = ∂h/∂x` (structural non-zeros only).
    fn constraints_jacobian(
        &self,
        x: &[f64; NX],
        p: &[f64; NP],
        h: &mut [f64; NH],
        jh: &mut [[f64; NX]; NH],
    );

    /// The Hessian of `muᵀ f` in `(x, u)` at `(x, u, p)`: `hxx = ∂²(muᵀf)/∂x²`,
    /// `huu = ∂²(muᵀf)/∂u²` (symmetric, both triangles) and `hxu = ∂²(muᵀf)/∂x∂u`, structural
    /// non-zeros only (as the Jacobian kernels). The exact Hessian's second-order adjoint of
    /// RK4 calls it at every stage point with that stage's adjoint `mu`. Generated models
    /// emit it from symbolic second derivatives; the default is central differences of
    /// [`Model::dynamics_jacobian`] (an `O(δ²)` approximation with `δ = 1e-5 (1 + |z|)`,
    /// writing every entry) for hand-written models.
    // Loop counters over const-length arrays.
    #[allow(
        clippy::too_many_arguments,
        clippy::indexing_slicing,
        clippy::needless_range_loop
    )]
    fn dynamics_hessian(
        &self,
        x: &[f64; NX],
        u: &[f64; NU],
        p: &[f64; NP],
        mu: &[f64; NX],
        hxx: &mut [[f64; NX]; NX],
        hxu: &mut [[f64; NU]; NX],
        huu: &mut [[f64; NU]; NU],
    ) {
        // Column `b` of the Hessian is `∂/∂z_b (muᵀ ∂f/∂z)`.
        let mut xdot = [0.0; NX];
        let mut col = |xp: &[f64; NX], up: &[f64; NU], xm: &[f64; NX], um: &[f64; NU], d: f64| {
            let (mut jxp, mut jup) = ([[0.0; NX]; NX], [[0.0; NU]; NX]);
            let (mut jxm, mut jum) = ([[0.0; NX]; NX], [[0.0; NU]; NX]);
            self.dynamics_jacobian(xp, up, p, &mut xdot, &mut jxp, &mut jup);
            self.dynamics_jacobian(xm, um, p, &mut xdot, &mut jxm, &mut jum);
            let mut cx = [0.0; NX];
            let mut cu = [0.0; NU];
            for (i, &m) in mu.iter().enumerate() {
                for (a, c) in cx.iter_mut().enumerate() {
                    *c += m * (jxp[i][a] - jxm[i][a]) / (2.0 * d);
                }
                for (a, c) in cu.iter_mut().enumerate() {
                    *c += m * (jup[i][a] - jum[i][a]) / (2.0 * d);
                }
            }
            (cx, cu)
        };
        let mut gxx = [[0.0; NX]; NX];
        let mut gux = [[0.0; NX]; NU];
        for b in 0..NX {
            let d = 1e-5 * (1.0 + x[b].abs());
            let (mut xp, mut xm) = (*x, *x);
            xp[b] += d;
            xm[b] -= d;
            let (cx, cu) = col(&xp, u, &xm, u, d);
            for a in 0..NX {
                gxx[a][b] = cx[a];
            }
            for a in 0..NU {
                gux[a][b] = cu[a];
            }
        }
        let mut guu = [[0.0; NU]; NU];
        let mut gxu = [[0.0; NU]; NX];
        for b in 0..NU {
            let d = 1e-5 * (1.0 + u[b].abs());
            let (mut up, mut um) = (*u, *u);
            up[b] += d;
            um[b] -= d;
            let (cx, cu) = col(x, &up, x, &um, d);
            for a in 0..NX {
                gxu[a][b] = cx[a];
            }
            for a in 0..NU {
                guu[a][b] = cu[a];
            }
        }
        for a in 0..NX {
            for b in 0..NX {
                hxx[a][b] = 0.5 * (gxx[a][b] + gxx[b][a]);
            }
            for b in 0..NU {
                hxu[a][b] = 0.5 * (gxu[a][b] + gux[b][a]);
            }
        }
        for a in 0..NU {
            for b in 0..NU {
                huu[a][b] = 0.5 * (guu[a][b] + guu[b][a]);
            }
        }
    }

    /// `acc += Tᵀ ∇²_{(x,u)}(muᵀ f)(x, u) T` for the stage tangent `T = [[ta, tb], [0, I]]`
    /// (`ta`, `tb`: the stage point's sensitivities to the interval's initial state and input,
    /// as [`Model::dynamics_tangent`] takes them; the columns of `ta` along
    /// [`Model::INERT_STATES`] are the unit vectors `e_j`): the exact Hessian's contribution of
    /// one RK4 stage, accumulated into `axx` (`∂²/∂x₀²`), `axu` and `auu` (both triangles; the
    /// rows and columns of `axx` along inert states receive nothing, as they are zero). It is
    /// the innermost kernel of the exact Hessian, called at every stage of every interval:
    /// generated models emit it as straight-line code over the structural non-zeros of the
    /// second derivatives (no zero tests, no `hxx` array) and of the stage tangents: `ta`,
    /// `tb` must be tangents of the RK4 recursion from `[I | 0]`, whose entries are zero
    /// wherever the state does not depend on that initial state or input (the generated
    /// kernel skips their products). The default calls [`Model::dynamics_hessian`] and forms
    /// the congruence with zero tests.
    #[allow(clippy::too_many_arguments)]
    fn dynamics_hessian_congruence(
        &self,
        x: &[f64; NX],
        u: &[f64; NU],
        p: &[f64; NP],
        mu: &[f64; NX],
        ta: &[[f64; NX]; NX],
        tb: &[[f64; NU]; NX],
        axx: &mut [[f64; NX]; NX],
        axu: &mut [[f64; NU]; NX],
        auu: &mut [[f64; NU]; NU],
    ) {
        let (mut hxx, mut hxu, mut huu) = ([[0.0; NX]; NX], [[0.0; NU]; NX], [[0.0; NU]; NU]);
        self.dynamics_hessian(x, u, p, mu, &mut hxx, &mut hxu, &mut huu);
        crate::hessian::add_congruence(
            ta,
            tb,
            &hxx,
            &hxu,
            &huu,
            &Self::INERT_STATES,
            axx,
            axu,
            auu,
        );
    }

    /// `xdot = f(x, u, p)` and the vector-Jacobian product `xbar = (∂f/∂x)ᵀ mu`: the exact
    /// Hessian's reverse sweep through one RK4 stage (`mu`: the stage derivative's adjoint).
    /// Each `xbar[l]` is the sum over the rows `i` in increasing order of `∂f_i/∂x_l · mu_i`
    /// (structural zeros, zero `mu_i` and inert columns contributing nothing), so that
    /// implementations agree but for the sign of a zero. Generated models emit it as
    /// straight-line code over the structural non-zeros; the default calls
    /// [`Model::dynamics_jacobian`] and multiplies densely.
    // Loop counters over const-length arrays.
    #[allow(clippy::indexing_slicing, clippy::needless_range_loop)]
    fn dynamics_vjp(
        &self,
        x: &[f64; NX],
        u: &[f64; NU],
        p: &[f64; NP],
        mu: &[f64; NX],
        xdot: &mut [f64; NX],
        xbar: &mut [f64; NX],
    ) {
        let mut jx = [[0.0; NX]; NX];
        let mut ju = [[0.0; NU]; NX];
        self.dynamics_jacobian(x, u, p, xdot, &mut jx, &mut ju);
        *xbar = [0.0; NX];
        for i in 0..NX {
            let m = mu[i];
            if m != 0.0 {
                for l in 0..NX {
                    // No derivative depends on an inert state: its column is zero.
                    if Self::INERT_STATES[l] {
                        continue;
                    }
                    xbar[l] += jx[i][l] * m;
                }
            }
        }
    }

    /// [`Model::dynamics_hessian_congruence`] and [`Model::dynamics_tangent`] at one stage
    /// point (`xdot`, `da`, `db` as the latter writes them): the exact Hessian's forward sweep
    /// needs both at every stage. Generated models evaluate the two kernels' expressions from
    /// one tape, so what they have in common (the trigonometry of a heading, say) is computed
    /// once, with the same values as the two kernels; the default calls them in turn.
    #[allow(clippy::too_many_arguments)]
    fn dynamics_tangent_congruence(
        &self,
        x: &[f64; NX],
        u: &[f64; NU],
        p: &[f64; NP],
        mu: &[f64; NX],
        ta: &[[f64; NX]; NX],
        tb: &[[f64; NU]; NX],
        xdot: &mut [f64; NX],
        da: &mut [[f64; NX]; NX],
        db: &mut [[f64; NU]; NX],
        axx: &mut [[f64; NX]; NX],
        axu: &mut [[f64; NU]; NX],
        auu: &mut [[f64; NU]; NU],
    ) {
        self.dynamics_hessian_congruence(x, u, p, mu, ta, tb, axx, axu, auu);
        self.dynamics_tangent(x, u, p, xdot, ta, tb, da, db);
    }

    /// `hxx = Σ_i mu_i ∂²y_i/∂x²` (symmetric, both triangles; structural non-zeros only), the
    /// output curvature of the exact Hessian (`mu_i = 2 weight_i y_i`). The default is central
    /// differences of [`Model::outputs_jacobian`] (as [`Model::dynamics_hessian`]'s).
    fn outputs_hessian(
        &self,
        x: &[f64; NX],
        p: &[f64; NP],
        mu: &[f64; NY],
        hxx: &mut [[f64; NX]; NX],
    ) {
        let mut y = [0.0; NY];
        row_curvature_by_differences(x, mu, hxx, |x, j| self.outputs_jacobian(x, p, &mut y, j));
    }

    /// `hxx = Σ_i mu_i ∂²h_i/∂x²` (symmetric, both triangles; structural non-zeros only), the
    /// constraint curvature of the exact Hessian (`mu`: the rows' multipliers). The default
    /// is central differences of [`Model::constraints_jacobian`].
    fn constraints_hessian(
        &self,
        x: &[f64; NX],
        p: &[f64; NP],
        mu: &[f64; NH],
        hxx: &mut [[f64; NX]; NX],
    ) {
        let mut h = [0.0; NH];
        row_curvature_by_differences(x, mu, hxx, |x, j| {
            self.constraints_jacobian(x, p, &mut h, j)
        });
    }

    /// Cost weights of `mode`: stage output weights `q` (k = 1..=N), input weights `r`
    /// (k = 0..N-1) and terminal output weights `q_terminal` (added at k = N). Weights may
    /// depend on parameters. Cost is `Σ q_i y_i² + Σ r_j u_j²` (no factor ½).
    /// Unknown `mode` writes zeros.
    fn weights(
        &self,
        mode: usize,
        p: &[f64; NP],
        q: &mut [f64; NY],
        r: &mut [f64; NU],
        q_terminal: &mut [f64; NY],
    );

    /// The mode controller `controller` should be in at measured state `x`, given it is in
    /// `mode` now: evaluates the spec's guards (and un-switches non-latching switches whose
    /// guard no longer holds). Unknown `controller` or `mode` returns `mode` unchanged.
    fn next_mode(&self, controller: usize, mode: usize, x: &[f64; NX], p: &[f64; NP]) -> usize;
}

/// `hxx = Σ_i mu_i ∂²r_i/∂x²` for rows `r(x)` whose Jacobian `jacobian(x, J)` writes, by
/// central differences of that Jacobian, symmetrised: the default curvature of
/// [`Model::outputs_hessian`] and [`Model::constraints_hessian`] for hand-written models
/// (generated models emit exact kernels).
#[allow(clippy::indexing_slicing, clippy::needless_range_loop)]
fn row_curvature_by_differences<const NX: usize, const NR: usize>(
    x: &[f64; NX],
    mu: &[f64; NR],
    hxx: &mut [[f64; NX]; NX],
    mut jacobian: impl FnMut(&[f64; NX], &mut [[f64; NX]; NR]),
) {
    let mut g = [[0.0; NX]; NX];
    for b in 0..NX {
        let d = 1e-5 * (1.0 + x[b].abs());
        let (mut xp, mut xm) = (*x, *x);
        xp[b] += d;
        xm[b] -= d;
        let (mut jp, mut jm) = ([[0.0; NX]; NR], [[0.0; NX]; NR]);
        jacobian(&xp, &mut jp);
        jacobian(&xm, &mut jm);
        for (i, &m) in mu.iter().enumerate() {
            for a in 0..NX {
                g[a][b] += m * (jp[i][a] - jm[i][a]) / (2.0 * d);
            }
        }
    }
    for a in 0..NX {
        for b in 0..NX {
            hxx[a][b] = 0.5 * (g[a][b] + g[b][a]);
        }
    }
}
