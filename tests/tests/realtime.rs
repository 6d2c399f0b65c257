//! The real-time split of a control period (`Controller::prepare` / `feedback`) on the
//! generated default fish controller: the split is exactly the RTI step when the state does
//! not change, and the feedback's state correction is first-order accurate.

use tsov_fish::experiments::PAPER_TARGETS;
use tsov_fish::nmpc::{DefaultFishController, build_default};
use tsov_runtime::integrator::Rk4;
use tsov_runtime::{Model, Policy, Step};

const NX: usize = 6;

/// A small seeded generator (xorshift64*), so the states are reproducible.
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `[-1, 1]`.
    fn sym(&mut self) -> f64 {
        2.0 * self.next_f64() - 1.0
    }
}

fn controller(rti: bool) -> DefaultFishController {
    let mut c = build_default("tsov").unwrap();
    let mut s = *c.settings();
    s.rti = rti;
    c.set_settings(s).unwrap();
    c
}

/// The model's one-period prediction: the plant of these tests.
fn advance(c: &DefaultFishController, x: &[f64; NX], u: &[f64; 2]) -> [f64; NX] {
    let mut xn = *x;
    one_period(c.model(), &mut xn, u, c.params());
    xn
}

fn one_period<const NP: usize, const NY: usize, M: Model<NX, 2, NP, NY, 0>>(
    m: &M,
    x: &mut [f64; NX],
    u: &[f64; 2],
    p: &[f64; NP],
) {
    Rk4::integrate(m, x, u, p, M::DT, M::SUBSTEPS);
}

/// Every field of two steps except the clock readings, bit for bit.
fn assert_same_step(a: &Step<2>, b: &Step<2>, what: &str) {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.u), bits(&b.u), "{what}: u {:?} vs {:?}", a.u, b.u);
    assert_eq!(a.cost.to_bits(), b.cost.to_bits(), "{what}: cost");
    assert_eq!(
        (
            a.status,
            a.iterations,
            a.qp_iterations,
            a.mode,
            a.mode_switched
        ),
        (
            b.status,
            b.iterations,
            b.qp_iterations,
            b.mode,
            b.mode_switched
        ),
        "{what}"
    );
}

/// `prepare_at(x)` then `feedback(x)` (no state change between the phases) gives exactly the
/// RTI step at `x` (`Settings::rti`), and `step` under `Policy::RealTime { iterations: 0 }`
/// is the same again: input, cost, status, counts, mode and the whole stored plan, bit for
/// bit, over a 60-step closed loop toward each of four targets.
#[test]
fn prepare_then_feedback_without_state_change_is_the_rti_step() {
    for target in [(4.0, 0.0), (-4.0, 4.0), (0.0, -4.0), (-4.0, -4.0)] {
        let mut rti = controller(true);
        let mut split = controller(true);
        let mut policy = build_default("tsov").unwrap();
        let s = policy
            .settings()
            .with_policy(Policy::RealTime { iterations: 0 });
        policy.set_settings(s).unwrap();
        for c in [&mut rti, &mut split, &mut policy] {
            c.set_target(target.0, target.1).unwrap();
        }
        let mut x = [0.0; NX];
        for k in 0..60 {
            let a = rti.step(&x).unwrap();
            split.prepare_at(&x).unwrap();
            assert!(split.is_prepared());
            let b = split.feedback(&x).unwrap();
            assert!(!b.prepared_in_feedback);
            let c = policy.step(&x).unwrap();
            let what = format!("target {target:?}, step {k}");
            assert_same_step(&a, &b, &what);
            assert_same_step(&a, &c, &what);
            assert_eq!(
                rti.inspect().controls().map(f64::to_bits),
                split.inspect().controls().map(f64::to_bits),
                "{what}: plan"
            );
            x = advance(&rti, &x, &a.u);
        }
    }
}

/// The feedback's correction is the first-order Taylor expansion in the initial state: at
/// 200 seeded states (closed-loop states toward the 8 paper targets), for a seeded
/// perturbation direction `d` scaled to `ε = 1e-3` and `ε = 1e-4`, the predicted terminal
/// state `x_N + Φ_N Δ` and cost `J + ∂J/∂x_0 · Δ` are compared against a full
/// re-simulation from `x̄ + Δ` with the prepared controls. A first-order model's error falls
/// with `ε²` (100× per decade, a wrong first-order term 10×); the fish's drag `|v| v` is only
/// once differentiable, so a perturbation that crosses `v = 0` sees a second derivative that
/// jumps and falls by less than 100×. Required are a fall of at least 20× (or an error at the
/// rounding floor) and, at `ε = 1e-4`, an error below half the uncorrected (zeroth-order)
/// one (the fish's second derivatives are large near rest, so at `ε = 1e-3` the correction
/// does not always win; the `ε²` fall is the test of first order).
#[test]
fn state_correction_is_first_order_accurate() {
    let seed = 21;
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ seed);
    let mut checked = 0;
    for &[tx, ty] in &PAPER_TARGETS {
        let mut c = controller(false);
        c.set_target(tx, ty).unwrap();
        let mut x = [0.0; NX];
        for k in 0..25 {
            c.prepare_at(&x).unwrap();
            let mut d = [0.0; NX];
            for v in &mut d {
                *v = rng.sym();
            }
            let w = *c.inspect().controls();
            let base_state = c.inspect().predicted_states()[19];
            let base_cost = c.inspect().cost().total;
            let mut errs = [[0.0f64; 2]; 2];
            let mut zeroth = [0.0f64; 2];
            for (e, eps) in [1e-3, 1e-4].into_iter().enumerate() {
                let xp: [f64; NX] = core::array::from_fn(|i| x[i] + eps * d[i]);
                let pred = c.predict_feedback(&xp).unwrap();
                let mut probe = c.clone();
                let cost = probe.inspect_mut().evaluate(&xp, &w).total;
                let exact = probe.inspect().predicted_states()[19];
                errs[e][0] = (0..NX)
                    .map(|i| (pred.terminal_state[i] - exact[i]).abs())
                    .fold(0.0, f64::max);
                errs[e][1] = (pred.cost - cost).abs();
                zeroth[0] = zeroth[0].max(
                    (0..NX)
                        .map(|i| (base_state[i] - exact[i]).abs())
                        .fold(0.0, f64::max)
                        * (e == 1) as u8 as f64,
                );
                if e == 1 {
                    zeroth[1] = (base_cost - cost).abs();
                }
            }
            if std::env::var("RT_DEBUG").is_ok() {
                eprintln!("{tx} {ty} {k}: {errs:?} {zeroth:?}");
            }
            for (q, name, floor) in [
                (0, "terminal state", 1e-12),
                (1, "cost", 1e-10 * (1.0 + base_cost.abs())),
            ] {
                let (e1, e2) = (errs[0][q], errs[1][q]);
                assert!(
                    e2 <= floor || e1 >= 20.0 * e2,
                    "seed {seed}, target ({tx}, {ty}), step {k}: {name} error {e1:.3e} at 1e-3, {e2:.3e} at 1e-4"
                );
                assert!(
                    e2 <= floor || e2 < 0.5 * zeroth[q],
                    "seed {seed}, target ({tx}, {ty}), step {k}: {name} error {e2:.3e}, uncorrected {:.3e}",
                    zeroth[q]
                );
            }
            checked += 1;
            let step = c.feedback(&x).unwrap();
            x = advance(&c, &x, &step.u);
        }
    }
    assert!(checked >= 200);
}

/// The real-time policy's closed loop (`Policy::RealTime { iterations: 2 }`, `prepare()` at
/// the model's prediction between the periods, `feedback(x)` at the measured state) on the
/// averaged plant, default configuration: all 8 paper targets within 2 cm and below 1 cm/s at
/// 100 s, as converged SQP, and every step within the policy's 3 iterations.
#[test]
fn realtime_policy_reaches_the_eight_paper_targets() {
    use tsov_fish::WaterCurrent;
    use tsov_fish::experiments::PlantKind;
    for &[tx, ty] in &PAPER_TARGETS {
        let mut c = build_default("tsov").unwrap();
        let s = c.settings().with_policy(Policy::RealTime { iterations: 2 });
        c.set_settings(s).unwrap();
        c.set_target(tx, ty).unwrap();
        let mut plant = PlantKind::Averaged.make(WaterCurrent::default());
        plant.reset([0.0; 6]);
        for k in 0..100 {
            if k > 0 {
                c.prepare();
                assert!(c.is_prepared());
            }
            let step = c.feedback(&plant.state()).unwrap();
            assert!(step.iterations <= 3, "({tx}, {ty}) step {k}");
            plant.advance(step.u, 1.0);
        }
        let x = plant.state();
        let (d, v) = ((x[0] - tx).hypot(x[1] - ty), x[3].hypot(x[4]));
        assert!(d < 0.02 && v < 0.01, "({tx}, {ty}): {d} m, {v} m/s");
    }
}
