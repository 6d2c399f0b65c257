//! The extended Kalman filter of the fish estimation spec through its generated C ABI layer,
//! called from Rust exactly as C calls it: predict and update through the C functions equal
//! the Rust `Estimator` to 1e-12 on seeded trajectories, and a NaN, an outlier, a NULL or a
//! misaligned pointer, an unknown parameter and a foreign handle each return their
//! `tsov_status` and leave the estimate as it was.
#![allow(unsafe_code)] // the test calls the layer's `unsafe extern "C"` functions.

use core::ptr;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tsov_generated::robotic_fish_ekf::{self as ekf, Estimator, NM, NU, NX};

include!(concat!(env!("OUT_DIR"), "/robotic_fish_ekf_capi.rs"));

use robotic_fish_ekf_capi as c;
use robotic_fish_ekf_capi::status as st;

/// Estimator memory: 16-byte aligned, larger than the estimator.
#[repr(C, align(16))]
struct Mem([u8; 1 << 12]);

fn init(m: &mut Mem) -> *mut c::EkfHandle {
    assert!(c::tsov_robotic_fish_ekf_ekf_size() <= m.0.len());
    assert!(c::tsov_robotic_fish_ekf_ekf_align() <= 16);
    let mut h = ptr::null_mut();
    // SAFETY: `m` is writable, aligned and large enough; `h` is a writable pointer.
    let s =
        unsafe { c::tsov_robotic_fish_ekf_ekf_init(m.0.as_mut_ptr().cast(), m.0.len(), &mut h) };
    assert_eq!(s, st::OK);
    h
}

fn state(h: *mut c::EkfHandle) -> [f64; NX] {
    let mut x = [0.0; NX];
    // SAFETY: `h` is initialised; `x` holds NX doubles.
    assert_eq!(
        unsafe { c::tsov_robotic_fish_ekf_ekf_state(h, x.as_mut_ptr()) },
        st::OK
    );
    x
}

fn covariance(h: *mut c::EkfHandle) -> [f64; NX * NX] {
    let mut p = [0.0; NX * NX];
    // SAFETY: `h` is initialised; `p` holds NX * NX doubles.
    assert_eq!(
        unsafe { c::tsov_robotic_fish_ekf_ekf_covariance(h, p.as_mut_ptr()) },
        st::OK
    );
    p
}

/// `|a − b| ≤ 1e-12 · max(1, |b|)` entry by entry.
fn assert_close(a: &[f64], b: &[f64], ctx: &str) {
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= 1e-12 * y.abs().max(1.0),
            "{ctx}: entry {i}: C {x:e}, Rust {y:e}"
        );
    }
}

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// 50 seeded trajectories of 20 steps: parameters set through `_ekf_set_param`, the initial
/// estimate through `_ekf_set_state_diag`, then predict and update through the C functions
/// and the Rust `Estimator` side by side; a tenth of the measurements are outliers, which
/// both reject.
#[test]
fn predict_and_update_through_c_equal_the_rust_estimator() {
    for seed in 0..50u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut m = Mem([0; 1 << 12]);
        let h = init(&mut m);
        let mut rust = Estimator::new();
        let mut params = *rust.params();
        params[ekf::param::SIGMA_POS] = rng.random_range(0.005..0.1);
        params[ekf::param::SIGMA_PSI] = rng.random_range(0.005..0.1);
        rust.set_params(&params).unwrap();
        for (i, v) in [ekf::param::SIGMA_POS, ekf::param::SIGMA_PSI]
            .into_iter()
            .map(|i| (i, params[i]))
        {
            // SAFETY: `h` is initialised.
            let s = unsafe { c::tsov_robotic_fish_ekf_ekf_set_param(h, i as u32, v) };
            assert_eq!(s, st::OK, "seed {seed}");
        }
        let x0: [f64; NX] = std::array::from_fn(|i| match i {
            0 | 1 => rng.random_range(-3.0..3.0),
            2 => rng.random_range(-3.0..3.0),
            _ => rng.random_range(-0.05..0.05),
        });
        let std0: [f64; NX] = std::array::from_fn(|_| rng.random_range(0.01..0.3));
        rust.set_state_diag(&x0, &std0).unwrap();
        // SAFETY: `h` is initialised; `x0` and `std0` hold NX doubles.
        let s =
            unsafe { c::tsov_robotic_fish_ekf_ekf_set_state_diag(h, x0.as_ptr(), std0.as_ptr()) };
        assert_eq!(s, st::OK, "seed {seed}");
        for k in 0..20 {
            let ctx = format!("seed {seed}, step {k}");
            let u: [f64; NU] = [rng.random_range(0.0..0.5), rng.random_range(-0.2..0.2)];
            rust.predict(&u).unwrap();
            // SAFETY: `h` is initialised; `u` holds NU doubles.
            assert_eq!(
                unsafe { c::tsov_robotic_fish_ekf_ekf_predict(h, u.as_ptr()) },
                st::OK
            );
            assert_close(&state(h), rust.state(), &ctx);
            assert_close(&covariance(h), rust.covariance().as_flattened(), &ctx);
            let outlier = rng.random_range(0..10) == 0;
            let x = *rust.state();
            let z: [f64; NM] = std::array::from_fn(|i| {
                x[i] + 0.02 * gaussian(&mut rng) + if outlier { 3.0 } else { 0.0 }
            });
            let r = rust.update(&z);
            let mut info = c::EkfInfo {
                nis: -1.0,
                gate: -1.0,
            };
            // SAFETY: `h` is initialised; `z` holds NM doubles; `info` is writable.
            let s = unsafe { c::tsov_robotic_fish_ekf_ekf_update(h, z.as_ptr(), &mut info) };
            match r {
                Ok(up) => {
                    assert_eq!(s, st::OK, "{ctx}");
                    assert_close(&[info.nis], &[up.nis], &ctx);
                    assert_eq!(info.gate, rust.gate(), "{ctx}");
                }
                Err(tsov_runtime::EstimatorError::Outlier { nis, gate }) => {
                    assert_eq!(s, st::ERR_MEASUREMENT_REJECTED, "{ctx}");
                    assert_close(&[info.nis, info.gate], &[nis, gate], &ctx);
                }
                Err(e) => panic!("{ctx}: the Rust estimator refused {z:?}: {e}"),
            }
            assert_close(&state(h), rust.state(), &ctx);
            assert_close(&covariance(h), rust.covariance().as_flattened(), &ctx);
        }
    }
}

/// Every refused call returns its code, and the estimate (state and covariance, bit for bit)
/// is the one before the call.
#[test]
fn refused_calls_are_codes_and_leave_the_estimate() {
    let mut m = Mem([0; 1 << 12]);
    let h = init(&mut m);
    let x0 = [1.0, -2.0, 0.5, 0.1, 0.0, 0.0, 0.01, -0.01];
    let std0 = [0.02, 0.02, 0.02, 0.05, 0.05, 0.05, 0.02, 0.02];
    // SAFETY: `h` is initialised; both arrays hold NX doubles.
    assert_eq!(
        unsafe { c::tsov_robotic_fish_ekf_ekf_set_state_diag(h, x0.as_ptr(), std0.as_ptr()) },
        st::OK
    );
    let u = [0.3, 0.05];
    // SAFETY: as above.
    assert_eq!(
        unsafe { c::tsov_robotic_fish_ekf_ekf_predict(h, u.as_ptr()) },
        st::OK
    );
    let (x_before, p_before) = (state(h), covariance(h));
    let unchanged = |what: &str| {
        assert_eq!(
            state(h).map(f64::to_bits),
            x_before.map(f64::to_bits),
            "{what}: x changed"
        );
        assert_eq!(
            covariance(h).map(f64::to_bits),
            p_before.map(f64::to_bits),
            "{what}: P changed"
        );
    };
    let z_ok = [x_before[0], x_before[1], x_before[2]];
    let mut info = c::EkfInfo {
        nis: -1.0,
        gate: -1.0,
    };

    // A NaN and an infinite measurement entry.
    for bad in [f64::NAN, f64::INFINITY] {
        for i in 0..NM {
            let mut z = z_ok;
            z[i] = bad;
            // SAFETY: `h` is initialised; `z` holds NM doubles; `info` is writable.
            let s = unsafe { c::tsov_robotic_fish_ekf_ekf_update(h, z.as_ptr(), &mut info) };
            assert_eq!(s, st::ERR_NON_FINITE_VALUE, "z[{i}] = {bad}");
            unchanged("non-finite z");
        }
    }
    // An outlier: 2 m off in X.
    let z = [z_ok[0] + 2.0, z_ok[1], z_ok[2]];
    // SAFETY: as above.
    let s = unsafe { c::tsov_robotic_fish_ekf_ekf_update(h, z.as_ptr(), &mut info) };
    assert_eq!(s, st::ERR_MEASUREMENT_REJECTED);
    assert!(
        info.nis > info.gate && info.gate > 0.0,
        "{} {}",
        info.nis,
        info.gate
    );
    unchanged("outlier");
    // NULL and misaligned pointers, a NaN input, an unknown parameter, a NaN gate.
    // SAFETY: each pointer is NULL, misaligned within a live buffer, or valid.
    unsafe {
        assert_eq!(
            c::tsov_robotic_fish_ekf_ekf_update(h, ptr::null(), &mut info),
            st::ERR_NULL_POINTER
        );
        assert_eq!(
            c::tsov_robotic_fish_ekf_ekf_update(ptr::null_mut(), z_ok.as_ptr(), &mut info),
            st::ERR_NULL_POINTER
        );
        let bytes = [0u8; 64];
        let odd = bytes.as_ptr().wrapping_add(1).cast::<f64>();
        assert_eq!(
            c::tsov_robotic_fish_ekf_ekf_update(h, odd, &mut info),
            st::ERR_MISALIGNED
        );
        assert_eq!(
            c::tsov_robotic_fish_ekf_ekf_predict(h, [f64::NAN, 0.0].as_ptr()),
            st::ERR_NON_FINITE_VALUE
        );
        assert_eq!(
            c::tsov_robotic_fish_ekf_ekf_predict(h, ptr::null()),
            st::ERR_NULL_POINTER
        );
        assert_eq!(
            c::tsov_robotic_fish_ekf_ekf_set_param(h, 10_000, 1.0),
            st::ERR_UNKNOWN_PARAM
        );
        assert_eq!(
            c::tsov_robotic_fish_ekf_ekf_set_param(h, ekf::param::SIGMA_POS as u32, f64::NAN),
            st::ERR_NON_FINITE_VALUE
        );
        assert_eq!(
            c::tsov_robotic_fish_ekf_ekf_set_param(h, ekf::param::SIGMA_POS as u32, -1.0),
            st::ERR_ESTIMATOR_SETTING
        );
        assert_eq!(
            c::tsov_robotic_fish_ekf_ekf_set_gate(h, f64::NAN),
            st::ERR_ESTIMATOR_SETTING
        );
        let mut xs = [f64::NAN; NX];
        xs[0] = 0.0;
        assert_eq!(
            c::tsov_robotic_fish_ekf_ekf_set_state_diag(h, xs.as_ptr(), std0.as_ptr()),
            st::ERR_NON_FINITE_VALUE
        );
        // An output inside the estimator's own memory.
        let inside = h.cast::<f64>().wrapping_add(2);
        assert_eq!(
            c::tsov_robotic_fish_ekf_ekf_state(h, inside),
            st::ERR_OVERLAP
        );
    }
    unchanged("refused calls");
    // A buffer that was never initialised, and one too short.
    let mut other = Mem([0; 1 << 12]);
    let foreign = other.0.as_mut_ptr().cast::<c::EkfHandle>();
    // SAFETY: `foreign` points to a live, aligned, zeroed buffer.
    unsafe {
        assert_eq!(
            c::tsov_robotic_fish_ekf_ekf_predict(foreign, u.as_ptr()),
            st::ERR_NOT_INITIALIZED
        );
        assert_eq!(
            c::tsov_robotic_fish_ekf_ekf_init(other.0.as_mut_ptr().cast(), 8, ptr::null_mut()),
            st::ERR_BUFFER_TOO_SMALL
        );
    }
    // An accepted update still works after all of that, and reset returns to x = 0, P = I.
    // SAFETY: as above.
    assert_eq!(
        unsafe { c::tsov_robotic_fish_ekf_ekf_update(h, z_ok.as_ptr(), &mut info) },
        st::OK
    );
    // SAFETY: `h` is initialised.
    assert_eq!(unsafe { c::tsov_robotic_fish_ekf_ekf_reset(h) }, st::OK);
    assert_eq!(state(h), [0.0; NX]);
    let mut eye = [0.0; NX * NX];
    for i in 0..NX {
        eye[i * NX + i] = 1.0;
    }
    assert_eq!(covariance(h), eye);
}
