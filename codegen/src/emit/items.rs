//! The generated module around the kernels: dimensions, the spec's named constants, the
//! index modules and the `Model` and `Controller` items.

use proc_macro2::TokenStream;
use quote::quote;
use tsov_model_spec::spec::Expr;

use super::{Emitter, paren};
use crate::literal::{doc, f64_is_negated, f64_tokens, ident, usize_tokens};
use crate::lower::const_expr_is_const_evaluable;
use crate::text::expr_text;

impl Emitter<'_> {
    fn const_items(&self) -> TokenStream {
        let mut out = TokenStream::new();
        for (i, c) in self.spec.consts.iter().enumerate() {
            let name = &self.consts[i];
            let text = expr_text(self.spec, &c.expr);
            let value = f64_tokens(c.value);
            let init = if matches!(c.expr, Expr::Num(_)) || !const_expr_is_const_evaluable(&c.expr)
            {
                value
            } else {
                self.const_expr(&c.expr).0
            };
            // A literal (`-10.0`) is its value: shown once.
            let literal = match &c.expr {
                Expr::Num(_) => true,
                Expr::Unary(_, a) => matches!(**a, Expr::Num(_)),
                _ => false,
            };
            let mut d = format!("`{}`", c.name);
            if !literal {
                d.push_str(&format!(" = `{text}`"));
            }
            d.push_str(&format!(" = {} (spec line {})", c.value, c.pos.line));
            if !c.doc.is_empty() {
                d.push_str(&format!(": {}", c.doc.trim()));
            }
            let d = doc(&d);
            out.extend(quote!(#d pub const #name: f64 = #init;));
        }
        out
    }

    fn const_expr(&self, e: &Expr) -> (TokenStream, u8) {
        use tsov_model_spec::spec::BinOp;
        let r = |e: &Expr, min: u8| {
            let (t, p) = self.const_expr(e);
            paren(t, p, min)
        };
        match e {
            Expr::Num(v) => (f64_tokens(*v), if f64_is_negated(*v) { 3 } else { 4 }),
            Expr::Const(i) => {
                let c = &self.consts[*i];
                (quote!(#c), 4)
            }
            Expr::Unary(_, a) => {
                let a = r(a, 4);
                (quote!(-#a), 3)
            }
            Expr::Binary(op, a, b) => {
                let (p, sym) = match op {
                    BinOp::Add => (1, quote!(+)),
                    BinOp::Sub => (1, quote!(-)),
                    BinOp::Mul => (2, quote!(*)),
                    BinOp::Div => (2, quote!(/)),
                };
                let (a, b) = (r(a, p), r(b, p + 1));
                (quote!(#a #sym #b), p)
            }
            Expr::Powi(a, n) => {
                let a = r(a, 4);
                let mut prod = a.clone();
                for _ in 1..*n {
                    prod = quote!(#prod * #a);
                }
                (prod, if *n == 1 { 4 } else { 2 })
            }
            // Not reached: `const_items` only calls this for const-evaluable expressions.
            _ => (quote!(f64::NAN), 4),
        }
    }

    fn index_modules(&self) -> TokenStream {
        let s = self.spec;
        let module = |name: &str, what: &str, items: Vec<(&String, &String)>| {
            let m = ident(name);
            let consts = items.iter().enumerate().map(|(i, (n, d))| {
                let c = ident(&self.index_ident(name, n));
                let i = usize_tokens(i);
                let d = doc(&if d.is_empty() {
                    format!("Index of {what} `{n}`.")
                } else {
                    format!("Index of {what} `{n}`: {}", d.trim())
                });
                quote!(#d pub const #c: usize = #i;)
            });
            let d = doc(&format!("Indices of the {what}s, in spec order."));
            quote!(#d pub mod #m { #(#consts)* })
        };
        let mut out = TokenStream::new();
        out.extend(module(
            "state",
            "state",
            s.states.iter().map(|x| (&x.name, &x.doc)).collect(),
        ));
        out.extend(module(
            "input",
            "input",
            s.inputs.iter().map(|x| (&x.name, &x.doc)).collect(),
        ));
        out.extend(module(
            "param",
            "parameter",
            s.params.iter().map(|x| (&x.name, &x.doc)).collect(),
        ));
        out.extend(module(
            "output",
            "output",
            s.outputs.iter().map(|x| (&x.name, &x.doc)).collect(),
        ));
        out.extend(module(
            "constraint",
            "path constraint",
            s.constraints.iter().map(|x| (&x.name, &x.doc)).collect(),
        ));
        out.extend(module(
            "mode",
            "mode",
            s.modes.iter().map(|x| (&x.name, &x.doc)).collect(),
        ));
        out.extend(module(
            "controller",
            "controller",
            s.controllers.iter().map(|x| (&x.name, &x.doc)).collect(),
        ));
        out
    }

    /// `NT` and `TARGET_PARAMS`: the spec's `target A, B, ...;` (none: `NT = 0`).
    fn target_items(&self) -> TokenStream {
        let s = self.spec;
        let nt = usize_tokens(s.target.len());
        let names: Vec<String> = (s.target.iter())
            .map(|&i| format!("`{}`", s.params[i].name))
            .collect();
        let nt_doc = if names.is_empty() {
            doc("Number of target parameters: none (the spec declares no `target`).")
        } else {
            doc(&format!(
                "Number of target parameters (`target {};`): the length of the array `Controller::set_target` takes.",
                names.join(", ").replace('`', "")
            ))
        };
        let params = s
            .target
            .iter()
            .map(|&i| self.index("param", &s.params[i].name));
        quote! {
            #nt_doc
            pub const NT: usize = #nt;
            /// The target parameters, in the order `Controller::set_target` takes their values
            /// (indices into `p`).
            pub const TARGET_PARAMS: [usize; NT] = [#(#params),*];
        }
    }

    /// The whole module: `#[doc]`s, `#[allow]`s and `pub mod <name> { ... }`.
    pub(crate) fn module(&self, module_doc: &str, rel_path: &str, sha: &str) -> TokenStream {
        let s = self.spec;
        let h = &s.horizon;
        let dims = [
            ("NX", s.states.len(), "Number of states `x`."),
            ("NU", s.inputs.len(), "Number of inputs `u`."),
            ("NP", s.params.len(), "Number of runtime parameters `p`."),
            (
                "NY",
                s.outputs.len(),
                "Number of outputs `y` (error states).",
            ),
            ("NH", s.constraints.len(), "Number of path constraints `h`."),
            ("N", h.n, "Prediction intervals `N`."),
            (
                "TC",
                h.tc,
                "Free control moves `Tc` (inputs from move `Tc - 1` on are held).",
            ),
        ];
        let dims = dims.iter().map(|(n, v, d)| {
            let (n, v, d) = (ident(n), usize_tokens(*v), doc(d));
            quote!(#d pub const #n: usize = #v;)
        });
        let dt = f64_tokens(h.dt);
        let target = self.target_items();
        let consts = self.const_items();
        let indices = self.index_modules();
        let model_impl = self.model_impl();
        let ng = if s.input_constraints.is_empty() {
            quote! {
                /// Rows of the slack formulation: one two-sided row per constraint and stage, relaxed by its slack.
                pub const NG: usize = N * NH;
            }
        } else {
            let nc = usize_tokens(s.input_constraints.len());
            quote! {
                /// Number of hard linear input constraints (each a row on every free move).
                pub const NC: usize = #nc;
                /// QP rows: one two-sided row per path constraint and stage (relaxed by its
                /// slack), then one plain row per input constraint and free move.
                pub const NG: usize = N * NH + TC * NC;
            }
        };
        let output_rates = self.output_rates_fn();
        let guards = self.guard_fns();
        let cost_kernels = self.cost_kernel_fns();
        let estimator = self.estimator_items();
        // After every kernel is rendered: only then is it known whether one calls it.
        let div_or_zero = if self.uses_div_or_zero.get() {
            quote! {
                /// `a / b`, or `0` where `b == 0`: the derivatives of `sqrt`, `hypot` and `atan2`
                /// at their non-differentiable points (a valid subgradient there, or the
                /// conventional `0` of `atan2` at the origin).
                #[inline(always)]
                fn div_or_zero(a: f64, b: f64) -> f64 {
                    if b == 0.0 { 0.0 } else { a / b }
                }
            }
        } else {
            TokenStream::new()
        };
        let m = ident(&s.name);
        let mdoc = doc(module_doc);
        let spec_doc =
            doc("The path of the spec this module was generated from, as the build named it.");
        let sha_doc = doc("SHA-256 of the spec's text (hex).");
        let model_doc = doc(&format!(
            "The `{}` model: implements [`tsov_runtime::model::Model`] with the kernels generated \
             from `{rel_path}`.",
            s.name
        ));
        quote! {
            #mdoc
            #[allow(
                non_snake_case,
                clippy::neg_cmp_op_on_partial_ord,
                clippy::excessive_precision,
                // Spec constants are the author's literals (2π or 1/√2 written out).
                clippy::approx_constant
            )]
            pub mod #m {
                #(#dims)*
                /// Decision variables of the condensed problem: `NU * TC` free inputs.
                pub const NW: usize = NU * TC;
                /// Decision variables including one slack per path constraint and stage.
                pub const NZ: usize = NW + N * NH;
                #ng
                /// Entries of the QP's packed triangular factor `R` (`NZ (NZ + 1) / 2`).
                pub const NR: usize = NZ * (NZ + 1) / 2;
                /// Length of one prediction interval (s), also the control period.
                pub const DT: f64 = #dt;
                #target
                #consts
                #indices
                #spec_doc
                pub const SPEC_PATH: &str = #rel_path;
                #sha_doc
                pub const SPEC_SHA256: &str = #sha;
                #model_doc
                #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
                pub struct Model;
                #model_impl
                #output_rates
                #guards
                #cost_kernels
                #div_or_zero
                /// The NMPC controller for this model (SQP over the condensed problem).
                pub type Controller = tsov_runtime::Controller<Model, NX, NU, NP, NY, NH, N, TC, NW, NZ, NG, NR>;
                #estimator
            }
        }
    }
}
