//! The `step` target: the fish's default controller with state, target, params and
//! settings decoded from bytes.

use tsov_generated::robotic_fish_default::{Controller, Model, NP, NX};
use tsov_runtime::Settings;
use tsov_runtime::model::Model as _;

use crate::{Outcome, no_panic};

/// Reads `f64`s from bytes: plain bits (NaN, inf and subnormals included) or, when a tag
/// byte says so, a small value, so that both extremes and realistic inputs occur.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn byte(&mut self) -> u8 {
        let b = self.bytes.get(self.at).copied().unwrap_or(0);
        self.at += 1;
        b
    }

    fn f64(&mut self) -> f64 {
        let tag = self.byte();
        if tag < 192 {
            // A realistic value: [-12.8, 12.7] in steps of 0.1, scaled by a power of ten.
            let v = f64::from(self.byte() as i8) / 10.0;
            v * 10f64.powi(i32::from(tag % 7) - 3)
        } else {
            let mut b = [0u8; 8];
            for x in &mut b {
                *x = self.byte();
            }
            f64::from_le_bytes(b)
        }
    }
}

/// Decodes `bytes` and runs up to 3 steps.
pub fn step(bytes: &[u8]) -> Result<Outcome, String> {
    no_panic("step", || run(bytes))?
}

fn run(bytes: &[u8]) -> Result<Outcome, String> {
    let mut r = Reader { bytes, at: 0 };
    let mut c = Controller::new();
    let mut s = Settings::default();
    let flags = r.byte();
    if flags & 1 != 0 {
        s.max_iter = usize::from(r.byte());
        s.max_iter_qp = usize::from(r.byte()) * 4;
        s.max_iter_ls = usize::from(r.byte() % 64);
        s.tol_step = r.f64();
        s.tol_stat = r.f64();
        s.tol_qp = r.f64();
        s.ls_armijo = r.f64();
        s.ls_backtrack = r.f64();
        s.reg_min = r.f64();
        s.reg_max = r.f64();
        s.newton_enable = flags & 2 != 0;
        s.warm_start = flags & 4 != 0;
        s.rti = flags & 8 != 0;
    }
    let settings_ok = c.set_settings(s).is_ok();
    let mut params_ok = 0usize;
    for _ in 0..usize::from(r.byte() % 8) {
        let i = usize::from(r.byte()) % (NP + 2);
        params_ok += usize::from(c.set_param(i, r.f64()).is_ok());
    }
    let target_ok = c.set_target(r.f64(), r.f64()).is_ok();
    let mut statuses = Vec::new();
    for _ in 0..1 + usize::from(r.byte() % 3) {
        let mut x = [0.0; NX];
        for v in &mut x {
            *v = r.f64();
        }
        match c.step(&x) {
            Ok(st) => {
                for (k, u) in st.u.iter().enumerate() {
                    let (lo, hi) = (Model::U_LO[k], Model::U_HI[k]);
                    if !u.is_finite() || *u < lo || *u > hi {
                        return Err(format!("step returned u[{k}] = {u} outside [{lo}, {hi}]"));
                    }
                }
                statuses.push(format!("{:?}", st.status));
            }
            Err(e) => statuses.push(format!("err {e:?}")),
        }
    }
    statuses.sort();
    statuses.dedup();
    Ok(Outcome {
        class: format!(
            "settings={settings_ok} params={} target={target_ok} {statuses:?}",
            params_ok.min(1)
        ),
    })
}
