//! The estimator items of a spec with a `measure` item: `NM`, the `measurement` index
//! module, the [`Measurement`](tsov_runtime::estimator::Measurement) impl on `Model` (the
//! measurements and their Jacobian, differentiated symbolically like every other kernel,
//! and the noise levels) and the `Estimator` type, the runtime's extended Kalman filter on
//! this model.

use proc_macro2::TokenStream;
use quote::quote;

use super::Emitter;
use crate::literal::{doc, ident, usize_tokens};
use crate::lower::Target;
use crate::text::expr_text;

impl Emitter<'_> {
    /// The estimator items, or nothing when the spec has no estimation model.
    pub(super) fn estimator_items(&self) -> TokenStream {
        let Some(est) = self.spec.estimation.as_ref() else {
            return TokenStream::new();
        };
        let nm = usize_tokens(est.measurements.len());
        let index = est.measurements.iter().enumerate().map(|(i, m)| {
            let c = ident(&self.index_ident("measurement", &m.name));
            let i = usize_tokens(i);
            let mut d = format!(
                "Index of measurement `{}` = `{}`, noise σ = `{}`{}",
                m.name,
                expr_text(self.spec, &m.expr),
                expr_text(self.spec, &m.noise),
                if m.angle { ", an angle" } else { "" }
            );
            if !m.doc.is_empty() {
                d.push_str(&format!(": {}", m.doc.trim()));
            } else {
                d.push('.');
            }
            let d = doc(&d);
            quote!(#d pub const #c: usize = #i;)
        });
        let names = est.measurements.iter().map(|m| m.name.as_str());
        let angle = est.measurements.iter().map(|m| m.angle);
        let (zb, zr) = self.assigning_body(&self.low.measurements);
        let (jb, jr) = self.assigning_body(&self.low.measurements_jacobian);
        let (sb, sr) = self.assigning_body(&self.low.measurement_noise);
        let (qb, qr) = self.assigning_body(&self.low.process_noise);
        let any_z = !est.measurements.is_empty();
        let any_jz = self
            .low
            .measurements_jacobian
            .roots
            .iter()
            .any(|(t, _)| matches!(t, Target::Jz(..)));
        let (zx, zp) = (self.arg_used("x", zr.x), self.arg_used("p", zr.p));
        let (jx, jp) = (self.arg_used("x", jr.x), self.arg_used("p", jr.p));
        let sp = self.arg_used("p", sr.p);
        let qp = self.arg_used("p", qr.p);
        let z = self.arg_used("z", any_z);
        let jz = self.arg_used("jz", any_jz);
        let sz = self.arg_used("sz", any_z);
        let sq = self.arg_used("sq", !self.spec.states.is_empty());
        quote! {
            /// Number of measurements `z` (the spec's `measure` items).
            pub const NM: usize = #nm;
            /// Indices of the measurements, in spec order.
            pub mod measurement { #(#index)* }
            impl tsov_runtime::estimator::Measurement<NX, NP, NM> for Model {
                const MEASUREMENT_NAMES: [&'static str; NM] = [#(#names),*];
                const ANGLE: [bool; NM] = [#(#angle),*];
                /// The measurements `z = h(x, p)`.
                fn measure(&self, #zx: &[f64; NX], #zp: &[f64; NP], #z: &mut [f64; NM]) { #zb }
                /// `z` and `jz = ∂h/∂x`, differentiated symbolically.
                fn measure_jacobian(&self, #jx: &[f64; NX], #jp: &[f64; NP], #z: &mut [f64; NM], #jz: &mut [[f64; NX]; NM]) { #jb }
                /// The measurement-noise standard deviations.
                fn measurement_noise(&self, #sp: &[f64; NP], #sz: &mut [f64; NM]) { #sb }
                /// The process-noise intensities, one per state.
                fn process_noise(&self, #qp: &[f64; NP], #sq: &mut [f64; NX]) { #qb }
            }
            /// The extended Kalman filter for this model: predicts with the controller's RK4
            /// and sensitivities, updates in Joseph form with the spec's measurements, gates
            /// outliers by chi-square.
            pub type Estimator = tsov_runtime::Estimator<Model, NX, NU, NP, NY, NH, NM>;
        }
    }
}
