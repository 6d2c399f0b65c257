//! The plant's physical parameters: paper Table 1 as a value, so that a plant can differ from
//! the model the controller was compiled from (parameter mismatch, `tsov sweep
//! --plant-param`, `--plant-mismatch`).
//!
//! [`PlantParams::TABLE1`] holds the constants of [`crate::fish`]; the plants evaluate the
//! same expressions with these fields, so a plant with `TABLE1` gives bit-identical runs to
//! one written with the constants. The controllers never see these values: their model is
//! the spec's.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::fish;

/// Table 1 of the paper, the values the plants use (the tail depth `d` enters only through
/// `K_t`, which is a parameter of its own).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantParams {
    /// Body mass `m_b` (kg).
    pub m_b: f64,
    /// Added mass in surge `m_ax` (kg).
    pub m_ax: f64,
    /// Added mass in sway `m_ay` (kg).
    pub m_ay: f64,
    /// Body moment of inertia `Λ_b` (kg·m²).
    pub lambda_b: f64,
    /// Added moment of inertia `Λ_az` (kg·m²).
    pub lambda_az: f64,
    /// Surge damping coefficient `K_x`.
    pub k_x: f64,
    /// Sway damping coefficient `K_y`.
    pub k_y: f64,
    /// Yaw damping coefficient `K_τ`.
    pub k_tau: f64,
    /// Tail coefficient `K_t` (kg·m²).
    pub k_t: f64,
    /// Scaling of the averaged tail force `K_force`.
    pub k_force: f64,
    /// Scaling of the averaged tail moment `K_moment`.
    pub k_moment: f64,
    /// Distance from the centre of gravity to the tail joint `r_bt` (m).
    pub r_bt: f64,
    /// Tail length `L` (m).
    pub tail_length: f64,
}

/// The names `--plant-param` accepts, as the specs spell them, in [`PlantParams`] order.
pub const PARAM_NAMES: [&str; 13] = [
    "m_b",
    "m_ax",
    "m_ay",
    "Lambda_b",
    "Lambda_az",
    "K_x",
    "K_y",
    "K_tau",
    "K_t",
    "K_force",
    "K_moment",
    "r_bt",
    "L",
];

/// A rejected plant parameter.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamError(pub String);

impl std::fmt::Display for ParamError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ParamError {}

impl Default for PlantParams {
    fn default() -> Self {
        Self::TABLE1
    }
}

impl PlantParams {
    /// Table 1 (the constants of [`crate::fish`]).
    pub const TABLE1: PlantParams = PlantParams {
        m_b: 1.0,
        m_ax: 2.0,
        m_ay: 2.0,
        lambda_b: 0.01,
        lambda_az: 0.01,
        k_x: fish::K_X,
        k_y: fish::K_Y,
        k_tau: fish::K_TAU,
        k_t: fish::K_T,
        k_force: fish::K_FORCE,
        k_moment: fish::K_MOMENT,
        r_bt: fish::R_BT,
        tail_length: fish::TAIL_LENGTH,
    };

    /// Surge mass with added mass, `M_x = m_b + m_ax` (kg).
    pub fn m_x(&self) -> f64 {
        self.m_b + self.m_ax
    }

    /// Sway mass with added mass, `M_y = m_b + m_ay` (kg).
    pub fn m_y(&self) -> f64 {
        self.m_b + self.m_ay
    }

    /// Yaw inertia with added inertia, `Λ_z = Λ_b + Λ_az` (kg·m²).
    pub fn lambda_z(&self) -> f64 {
        self.lambda_b + self.lambda_az
    }

    fn fields_mut(&mut self) -> [&mut f64; 13] {
        [
            &mut self.m_b,
            &mut self.m_ax,
            &mut self.m_ay,
            &mut self.lambda_b,
            &mut self.lambda_az,
            &mut self.k_x,
            &mut self.k_y,
            &mut self.k_tau,
            &mut self.k_t,
            &mut self.k_force,
            &mut self.k_moment,
            &mut self.r_bt,
            &mut self.tail_length,
        ]
    }

    /// The values in [`PARAM_NAMES`] order.
    pub fn values(&self) -> [f64; 13] {
        let mut p = *self;
        p.fields_mut().map(|v| *v)
    }

    /// Sets parameter `name` ([`PARAM_NAMES`]) to `value`. The value must be finite, and
    /// nonzero with the sign of its Table 1 value (a mass, damping or gain of the wrong sign
    /// is another machine, not a mismatch); the masses and inertias must stay positive.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        let index = PARAM_NAMES.iter().position(|n| *n == name).ok_or_else(|| {
            ParamError(format!(
                "unknown plant parameter `{}` (expected one of {})",
                crate::short(name),
                PARAM_NAMES.join(", ")
            ))
        })?;
        let nominal = Self::TABLE1.values()[index];
        if !value.is_finite() || value == 0.0 || value.signum() != nominal.signum() {
            return Err(ParamError(format!(
                "plant parameter `{name}` = {value}: must be finite, nonzero and of the sign \
                 of its Table 1 value {nominal}"
            )));
        }
        if value.abs() > 1e3 * nominal.abs() || value.abs() < 1e-3 * nominal.abs() {
            return Err(ParamError(format!(
                "plant parameter `{name}` = {value}: must be within a factor of 1000 of its \
                 Table 1 value {nominal}"
            )));
        }
        if let Some(f) = self.fields_mut().into_iter().nth(index) {
            *f = value;
        }
        Ok(())
    }

    /// Every value multiplied by its own factor `1 + δ`, `δ` uniform in `[−rel, rel]`, drawn
    /// from `rng` in [`PARAM_NAMES`] order (the relative mismatch of a sweep case). `rel` is
    /// in `[0, 0.9]`, so no value changes sign.
    pub fn perturbed(&self, rel: f64, rng: &mut impl Rng) -> PlantParams {
        let rel = rel.clamp(0.0, 0.9);
        let mut p = *self;
        for v in p.fields_mut() {
            let delta = rel * (2.0 * rng.random::<f64>() - 1.0);
            *v *= 1.0 + delta;
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn table1_matches_the_constants() {
        let p = PlantParams::TABLE1;
        assert_eq!(p.m_x(), fish::M_X);
        assert_eq!(p.m_y(), fish::M_Y);
        assert_eq!(p.lambda_z(), fish::LAMBDA_Z);
    }

    #[test]
    fn set_checks_name_sign_and_range() {
        let mut p = PlantParams::TABLE1;
        p.set("K_x", 2.4).unwrap();
        assert_eq!(p.k_x, 2.4);
        p.set("K_moment", -12.0).unwrap();
        assert_eq!(p.k_moment, -12.0);
        for (n, v) in [
            ("K_x", -1.0),
            ("K_x", 0.0),
            ("K_x", f64::NAN),
            ("K_x", 1e308),
            ("K_moment", 10.0),
        ] {
            assert!(p.set(n, v).is_err(), "{n} = {v}");
        }
        let e = p.set("K_q", 1.0).unwrap_err().to_string();
        assert!(e.contains("unknown plant parameter `K_q`"), "{e}");
    }

    #[test]
    fn perturbation_is_seeded_and_bounded() {
        let seed = 11;
        let a = PlantParams::TABLE1.perturbed(0.2, &mut ChaCha8Rng::seed_from_u64(seed));
        let b = PlantParams::TABLE1.perturbed(0.2, &mut ChaCha8Rng::seed_from_u64(seed));
        assert_eq!(a, b, "seed {seed}");
        for (x, n) in a.values().iter().zip(PlantParams::TABLE1.values()) {
            let r = x / n;
            assert!((0.8..=1.2).contains(&r), "seed {seed}: ratio {r}");
        }
        assert_ne!(a, PlantParams::TABLE1);
    }
}
