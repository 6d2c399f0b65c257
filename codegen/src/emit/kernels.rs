//! The `Model` trait impl and its first-order kernels: `dynamics`, the Jacobians, the
//! outputs, constraints and their cost-specific Jacobians, and `output_rates`.

use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};
use tsov_model_spec::spec::IntegratorKind;

use super::{Emitter, bullet};
use crate::literal::{doc, f64_tokens, ident, usize_tokens};
use crate::lower::{Kernel, Target};
use crate::text::expr_text;

impl Emitter<'_> {
    fn state_list_doc(&self) -> String {
        let mut s = String::new();
        for st in &self.spec.states {
            s.push_str(&bullet(&format!(
                "`d{}/dt = {}`{}",
                st.name,
                expr_text(self.spec, &st.der),
                if st.doc.is_empty() {
                    String::new()
                } else {
                    format!(" — {}", st.doc.trim())
                }
            )));
        }
        s
    }

    fn output_list_doc(&self) -> String {
        let mut s = String::new();
        for o in &self.spec.outputs {
            s.push_str(&bullet(&format!(
                "`{} = {}`{}",
                o.name,
                expr_text(self.spec, &o.expr),
                if o.doc.is_empty() {
                    String::new()
                } else {
                    format!(" — {}", o.doc.trim())
                }
            )));
        }
        s
    }

    fn constraint_list_doc(&self) -> String {
        let mut s = String::new();
        for c in &self.spec.constraints {
            s.push_str(&bullet(&format!(
                "`{}`: `{} <= {} <= {}`{}",
                c.name,
                c.lo,
                expr_text(self.spec, &c.expr),
                c.hi,
                if c.doc.is_empty() {
                    String::new()
                } else {
                    format!(" — {}", c.doc.trim())
                }
            )));
        }
        s
    }

    /// The trait impl.
    pub(super) fn model_impl(&self) -> TokenStream {
        let consts = self.model_consts();
        let dynamics = self.dynamics_fn();
        let dynamics_jacobian = self.dynamics_jacobian_fn();
        let dynamics_tangent = self.dynamics_tangent_fn();
        // Left out, the trait's default (`rk4_sensitivities_generic` over `dynamics_tangent`)
        // computes the same products in a loop: the size option's trade.
        let rk4_sensitivities = if self.options.fused_rk4 {
            self.rk4_sensitivities_fn()
        } else {
            TokenStream::new()
        };
        let outputs = self.outputs_fns();
        let cost_outputs_jacobian = self.cost_outputs_jacobian_fn();
        let constraints = self.constraints_fns();
        let hessians = self.hessian_fns();
        let weights = self.weights_fn();
        let next_mode = self.next_mode_fn();
        quote! {
            impl tsov_runtime::model::Model<NX, NU, NP, NY, NH> for Model {
                #consts

                #dynamics
                #dynamics_jacobian
                #dynamics_tangent
                #rk4_sensitivities
                #outputs
                #cost_outputs_jacobian
                #constraints
                #hessians
                #weights
                #next_mode
            }
        }
    }

    /// The trait's associated constants: names, defaults, bounds, horizon, modes.
    fn model_consts(&self) -> TokenStream {
        let s = self.spec;
        let strs = |v: Vec<&String>| quote!([#(#v),*]);
        let name = &s.name;
        let state_names = strs(s.states.iter().map(|x| &x.name).collect());
        let input_names = strs(s.inputs.iter().map(|x| &x.name).collect());
        let param_names = strs(s.params.iter().map(|x| &x.name).collect());
        let output_names = strs(s.outputs.iter().map(|x| &x.name).collect());
        let defaults = s.params.iter().map(|p| f64_tokens(p.default));
        let u_lo = s.inputs.iter().map(|i| f64_tokens(i.lo));
        let u_hi = s.inputs.iter().map(|i| f64_tokens(i.hi));
        let constraints = s.constraints.iter().map(|c| {
            let (n, lo, hi) = (&c.name, f64_tokens(c.lo), f64_tokens(c.hi));
            let soft = match c.soft {
                Some((l1, l2)) => {
                    let (l1, l2) = (f64_tokens(l1), f64_tokens(l2));
                    quote!(Some(tsov_runtime::model::SoftPenalty { l1: #l1, l2: #l2 }))
                }
                None => quote!(None),
            };
            quote!(tsov_runtime::model::ConstraintInfo { name: #n, lo: #lo, hi: #hi, soft: #soft })
        });
        // Emitted only when the spec has input constraints: the trait's default is "none".
        let input_constraints = if s.input_constraints.is_empty() {
            quote!()
        } else {
            let rows = s.input_constraints.iter().map(|c| {
                let (n, lo, hi) = (&c.name, f64_tokens(c.lo), f64_tokens(c.hi));
                let a = c.coeffs.iter().map(|v| f64_tokens(*v));
                quote!(tsov_runtime::model::InputConstraintInfo { name: #n, coeffs: [#(#a),*], lo: #lo, hi: #hi })
            });
            quote!(const INPUT_CONSTRAINTS: &'static [tsov_runtime::model::InputConstraintInfo<NU>] = &[#(#rows),*];)
        };
        let integrator = match s.horizon.integrator {
            IntegratorKind::Rk4 => quote!(tsov_runtime::model::Integrator::Rk4),
        };
        let substeps = usize_tokens(s.horizon.substeps);
        let mode_names = s.modes.iter().map(|m| &m.name);
        let controllers = s.controllers.iter().map(|c| {
            let n = &c.name;
            let m = self.index("mode", &s.modes[c.initial].name);
            quote!(tsov_runtime::model::ControllerInfo { name: #n, initial_mode: #m })
        });
        let target = match s.target {
            Some((a, b)) => {
                let (a, b) = (
                    self.index("param", &s.params[a].name),
                    self.index("param", &s.params[b].name),
                );
                quote!(Some((#a, #b)))
            }
            None => quote!(None),
        };
        let inert = self.inert_states();
        quote! {
            const NAME: &'static str = #name;
            const STATE_NAMES: [&'static str; NX] = #state_names;
            const INPUT_NAMES: [&'static str; NU] = #input_names;
            const PARAM_NAMES: [&'static str; NP] = #param_names;
            const OUTPUT_NAMES: [&'static str; NY] = #output_names;
            const DEFAULT_PARAMS: [f64; NP] = [#(#defaults),*];
            const U_LO: [f64; NU] = [#(#u_lo),*];
            const U_HI: [f64; NU] = [#(#u_hi),*];
            const CONSTRAINTS: [tsov_runtime::model::ConstraintInfo; NH] = [#(#constraints),*];
            #input_constraints
            const N: usize = N;
            const TC: usize = TC;
            const DT: f64 = DT;
            const INTEGRATOR: tsov_runtime::model::Integrator = #integrator;
            const SUBSTEPS: usize = #substeps;
            const MODE_NAMES: &'static [&'static str] = &[#(#mode_names),*];
            const CONTROLLERS: &'static [tsov_runtime::model::ControllerInfo] = &[#(#controllers),*];
            const TARGET: Option<(usize, usize)> = #target;
            const INERT_STATES: [bool; NX] = [#(#inert),*];
        }
    }

    /// `dynamics`: one assignment per state row.
    fn dynamics_fn(&self) -> TokenStream {
        let (dyn_body, r) = self.assigning_body(&self.low.dynamics);
        let (xa, ua, pa) = (
            self.arg_used("x", r.x),
            self.arg_used("u", r.u),
            self.arg_used("p", r.p),
        );
        let xdot = &self.out_arg(&self.low.dynamics, "xdot", |t| matches!(t, Target::Xdot(_)));
        let dynamics_doc = doc(&format!(
            "The dynamics `{} = f(x, u, p)`, one row per state:\n\n{}",
            self.a("xdot"),
            self.state_list_doc()
        ));
        quote! {
            #dynamics_doc
            fn dynamics(&self, #xa: &[f64; NX], #ua: &[f64; NU], #pa: &[f64; NP], #xdot: &mut [f64; NX]) {
                #dyn_body
            }
        }
    }

    /// `dynamics_jacobian`: `f` and the structural non-zeros of `∂f/∂x`, `∂f/∂u`.
    fn dynamics_jacobian_fn(&self) -> TokenStream {
        let s = self.spec;
        let dj = &self.low.dynamics_jacobian;
        let (dj_body, r) = self.assigning_body(dj);
        let (xa, ua, pa) = (
            self.arg_used("x", r.x),
            self.arg_used("u", r.u),
            self.arg_used("p", r.p),
        );
        let xdot = &self.out_arg(dj, "xdot", |t| matches!(t, Target::Xdot(_)));
        let jx = &self.out_arg(dj, "jx", |t| matches!(t, Target::Jx(..)));
        let ju = &self.out_arg(dj, "ju", |t| matches!(t, Target::Ju(..)));
        let nnz_x = count(dj, |t| matches!(t, Target::Jx(..)));
        let nnz_u = count(dj, |t| matches!(t, Target::Ju(..)));
        let dj_doc = doc(&format!(
            "`f` with its Jacobians `{jx} = ∂f/∂x` ({nnz_x} structural non-zeros of {}) and \
             `{ju} = ∂f/∂u` ({nnz_u} of {}), differentiated symbolically from the rows of \
             [`Model::dynamics`](tsov_runtime::model::Model::dynamics); entries not written are \
             structurally zero.",
            s.states.len() * s.states.len(),
            s.states.len() * s.inputs.len()
        ));
        quote! {
            #dj_doc
            fn dynamics_jacobian(
                &self,
                #xa: &[f64; NX],
                #ua: &[f64; NU],
                #pa: &[f64; NP],
                #xdot: &mut [f64; NX],
                #jx: &mut [[f64; NX]; NX],
                #ju: &mut [[f64; NU]; NX],
            ) {
                #dj_body
            }
        }
    }

    /// A kernel of `x` and `p` writing the rows `out` (`NY` or `NH` of them, `rows`) and,
    /// with `jac`, their Jacobian: `outputs`, `constraints` and their Jacobians.
    fn xp_kernel(
        &self,
        kernel: &Kernel,
        method: &str,
        out: &str,
        jac: Option<&str>,
        rows: &str,
        docs: String,
    ) -> TokenStream {
        let (b, r) = self.assigning_body(kernel);
        let (xa, pa) = (self.arg_used("x", r.x), self.arg_used("p", r.p));
        let m = format_ident!("{method}");
        let o = self.arg_used(
            out,
            kernel
                .roots
                .iter()
                .any(|(t, _)| matches!(t, Target::Y(_) | Target::H(_))),
        );
        let d = doc(&docs);
        let rows = ident(rows);
        match jac {
            None => quote! {
                #d
                fn #m(&self, #xa: &[f64; NX], #pa: &[f64; NP], #o: &mut [f64; #rows]) { #b }
            },
            Some(j) => {
                let j = self.arg_used(
                    j,
                    kernel
                        .roots
                        .iter()
                        .any(|(t, _)| matches!(t, Target::Jy(..) | Target::Jh(..))),
                );
                quote! {
                    #d
                    fn #m(&self, #xa: &[f64; NX], #pa: &[f64; NP], #o: &mut [f64; #rows], #j: &mut [[f64; NX]; #rows]) { #b }
                }
            }
        }
    }

    /// `outputs` and `outputs_jacobian`.
    fn outputs_fns(&self) -> TokenStream {
        let s = self.spec;
        let outputs_doc = format!(
            "The error outputs `y = g(x, p)` the cost weighs:\n\n{}",
            self.output_list_doc()
        );
        let outputs = self.xp_kernel(&self.low.outputs, "outputs", "y", None, "NY", outputs_doc);
        let oj_nnz = count(&self.low.outputs_jacobian, |t| matches!(t, Target::Jy(..)));
        let outputs_jacobian = self.xp_kernel(
            &self.low.outputs_jacobian,
            "outputs_jacobian",
            "y",
            Some("jy"),
            "NY",
            format!(
                "`y` and `jy = ∂g/∂x` ({oj_nnz} structural non-zeros of {}), differentiated symbolically.",
                s.outputs.len() * s.states.len()
            ),
        );
        quote!(#outputs #outputs_jacobian)
    }

    /// `constraints` and `constraints_jacobian`.
    fn constraints_fns(&self) -> TokenStream {
        let s = self.spec;
        let constraints_doc = format!(
            "The path-constraint expressions `h(x, p)` (bounds in `CONSTRAINTS`):\n\n{}",
            self.constraint_list_doc()
        );
        let constraints = self.xp_kernel(
            &self.low.constraints,
            "constraints",
            "h",
            None,
            "NH",
            constraints_doc,
        );
        let cj_nnz = count(&self.low.constraints_jacobian, |t| {
            matches!(t, Target::Jh(..))
        });
        let constraints_jacobian = self.xp_kernel(
            &self.low.constraints_jacobian,
            "constraints_jacobian",
            "h",
            Some("jh"),
            "NH",
            format!(
                "`h` and `jh = ∂h/∂x` ({cj_nnz} structural non-zeros of {}), differentiated symbolically.",
                s.constraints.len() * s.states.len()
            ),
        );
        quote!(#constraints #constraints_jacobian)
    }

    fn cost_kernel_fn_name(k: usize) -> Ident {
        format_ident!("cost_outputs_jacobian_{k}")
    }

    fn output_names_text(&self, outputs: &[usize]) -> String {
        let v: Vec<String> = outputs
            .iter()
            .map(|&i| format!("`{}`", self.spec.outputs[i].name))
            .collect();
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    }

    fn mode_names_text(&self, modes: &[usize]) -> String {
        let v: Vec<String> = modes
            .iter()
            .map(|&m| format!("`{}`", self.spec.modes[m].name))
            .collect();
        v.join(", ")
    }

    /// `Model::cost_outputs_jacobian`: a dispatch on the mode to the kernel of the outputs it
    /// weighs; modes that weigh every output (and unknown modes) use `outputs_jacobian`.
    /// Nothing is emitted when no mode leaves an output out (the trait's default is the same).
    fn cost_outputs_jacobian_fn(&self) -> TokenStream {
        let cks = &self.low.cost_outputs_jacobian;
        if cks.is_empty() {
            return TokenStream::new();
        }
        let (xa, pa, y, jy, mode) = (
            self.a("x"),
            self.a("p"),
            self.a("y"),
            self.a("jy"),
            self.a("mode"),
        );
        let arms = cks.iter().enumerate().map(|(k, ck)| {
            let modes = ck
                .modes
                .iter()
                .map(|&m| self.index("mode", &self.spec.modes[m].name));
            let f = Self::cost_kernel_fn_name(k);
            quote!(#(#modes)|* => #f(#xa, #pa, #y, #jy),)
        });
        let mut d = String::from(
            "`y` and `jy = ∂g/∂x` of the outputs `mode` weighs (stage or terminal), for the \
             linearisation; the rows of the other outputs are left as they are. Report-only \
             outputs cost nothing there:\n\n",
        );
        for (k, ck) in cks.iter().enumerate() {
            d.push_str(&bullet(&format!(
                "{}: {} (`{}`)",
                self.mode_names_text(&ck.modes),
                self.output_names_text(&ck.outputs),
                Self::cost_kernel_fn_name(k)
            )));
        }
        d.push_str(&bullet(
            "every other mode: all outputs (`outputs_jacobian`)",
        ));
        let d = doc(&d);
        quote! {
            #d
            fn cost_outputs_jacobian(&self, #mode: usize, #xa: &[f64; NX], #pa: &[f64; NP], #y: &mut [f64; NY], #jy: &mut [[f64; NX]; NY]) {
                match #mode {
                    #(#arms)*
                    _ => self.outputs_jacobian(#xa, #pa, #y, #jy),
                }
            }
        }
    }

    /// The kernels `Model::cost_outputs_jacobian` dispatches to, one per distinct set of
    /// weighted outputs.
    pub(super) fn cost_kernel_fns(&self) -> TokenStream {
        let mut out = TokenStream::new();
        for (k, ck) in self.low.cost_outputs_jacobian.iter().enumerate() {
            let (b, r) = self.assigning_body(&ck.kernel);
            let (xa, pa) = (self.arg_used("x", r.x), self.arg_used("p", r.p));
            let y = self.out_arg(&ck.kernel, "y", |t| matches!(t, Target::Y(_)));
            let jy = self.out_arg(&ck.kernel, "jy", |t| matches!(t, Target::Jy(..)));
            let nnz = ck
                .kernel
                .roots
                .iter()
                .filter(|(t, _)| matches!(t, Target::Jy(..)))
                .count();
            let f = Self::cost_kernel_fn_name(k);
            let d = doc(&format!(
                "`y` and `jy` of {} only ({nnz} structural non-zeros): the outputs weighed by {}.",
                self.output_names_text(&ck.outputs),
                self.mode_names_text(&ck.modes)
            ));
            out.extend(quote! {
                #d
                fn #f(#xa: &[f64; NX], #pa: &[f64; NP], #y: &mut [f64; NY], #jy: &mut [[f64; NX]; NY]) {
                    #b
                }
            });
        }
        out
    }

    pub(super) fn output_rates_fn(&self) -> TokenStream {
        let (b, r) = self.assigning_body(&self.low.output_rates);
        let (xa, ua, pa) = (
            self.arg_used("x", r.x),
            self.arg_used("u", r.u),
            self.arg_used("p", r.p),
        );
        let ydot = &self.out_arg(&self.low.output_rates, "ydot", |t| {
            matches!(t, Target::Ydot(_))
        });
        let d = doc(&format!(
            "The output rates `ydot = dy/dt = ∂g/∂x · f(x, u, p)` (chain rule over the structural \
             non-zeros of `∂g/∂x`); for the fish's `V_e`, `alpha_h`, `alpha_v` these are the paper's \
             hand-derived eq. (22), here exact for the regularised outputs:\n\n{}",
            self.output_list_doc()
        ));
        quote! {
            impl Model {
                #d
                pub fn output_rates(&self, #xa: &[f64; NX], #ua: &[f64; NU], #pa: &[f64; NP], #ydot: &mut [f64; NY]) {
                    #b
                }
            }
        }
    }
}

/// The roots of `kernel` whose target satisfies `is` (structural non-zeros, for docs).
fn count(kernel: &Kernel, is: fn(&Target) -> bool) -> usize {
    kernel.roots.iter().filter(|(t, _)| is(t)).count()
}
