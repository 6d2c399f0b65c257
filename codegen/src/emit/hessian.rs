//! The second-derivative kernels: `dynamics_hessian` and the row Hessians
//! `outputs_hessian` and `constraints_hessian`, contracted with a runtime multiplier.

use std::collections::BTreeMap;

use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};
use tsov_model_spec::spec::ModelSpec;

use super::{Emitter, Reads};
use crate::literal::{doc, ident};
use crate::lower::{Kernel, Target};

impl Emitter<'_> {
    /// A second-derivative kernel contracted with a runtime multiplier `mu`:
    /// `Σ_i mu_i ∂²(row i)/∂z_a∂z_b` for every `(a, b)` with a structural non-zero, written
    /// to both triangles. `kernel`'s roots are the upper-triangle entries (`Fzz`, `Yxx` or
    /// `Hxx`); `nx` is the number of state coordinates (the rest, for `Fzz`, are inputs).
    /// Returns the statements and whether the body reads `x`, `u`, `p`, `mu`, and writes
    /// `hxx`, `hxu`, `huu`.
    pub(super) fn hessian_body(
        &self,
        kernel: &Kernel,
        mult: &str,
    ) -> (TokenStream, Reads, [bool; 4]) {
        let body = self.body(kernel);
        let mut ts = body.stmts;
        let (entries, writes) = self.hessian_entries(kernel, body.roots, mult);
        ts.extend(entries);
        (ts, body.reads, writes)
    }

    /// The second half of [`Emitter::hessian_body`]: the kernel's roots (their expressions
    /// `exprs`, from a tape emitted before) bound to locals and contracted with the
    /// multipliers into the entries.
    pub(super) fn hessian_entries(
        &self,
        kernel: &Kernel,
        exprs: Vec<TokenStream>,
        mult: &str,
    ) -> (TokenStream, [bool; 4]) {
        let s = self.spec;
        let nx = s.states.len();
        let mut ts = TokenStream::new();
        let taken = |pre: &str| self.name_taken(pre);
        let pre = if taken("d2_") { "second_" } else { "d2_" };
        // (a, b) -> [(multiplier row, local)]
        let mut entries: BTreeMap<(usize, usize), Vec<(usize, Ident)>> = BTreeMap::new();
        for ((t, _), e) in kernel.roots.iter().zip(exprs) {
            let (i, a, b) = match *t {
                Target::Fzz(i, a, b) | Target::Yxx(i, a, b) | Target::Hxx(i, a, b) => (i, a, b),
                _ => unreachable!("hessian kernels hold second derivatives only"),
            };
            let name = format_ident!("{pre}{i}_{a}_{b}");
            ts.extend(quote!(let #name = #e;));
            entries.entry((a, b)).or_default().push((i, name));
        }
        let mu = self.a("mu");
        let st = |i: usize| self.index("state", &s.states[i].name);
        let inp = |i: usize| self.index("input", &s.inputs[i].name);
        let row = |i: usize| match mult {
            "state" => st(i),
            "output" => self.index("output", &s.outputs[i].name),
            _ => self.index("constraint", &s.constraints[i].name),
        };
        let (hxx, hxu, huu) = (self.a("hxx"), self.a("hxu"), self.a("huu"));
        let mut writes = [!entries.is_empty(), false, false, false];
        for ((a, b), terms) in &entries {
            let sum = terms.iter().map(|(i, n)| {
                let r = row(*i);
                quote!(#mu[#r] * #n)
            });
            let sum = quote!(#(#sum)+*);
            if *b < nx {
                writes[1] = true;
                let (sa, sb) = (st(*a), st(*b));
                if a == b {
                    ts.extend(quote!(#hxx[#sa][#sa] = #sum;));
                } else {
                    ts.extend(quote! {
                        #hxx[#sa][#sb] = #sum;
                        #hxx[#sb][#sa] = #hxx[#sa][#sb];
                    });
                }
            } else if *a < nx {
                writes[2] = true;
                let (sa, ib) = (st(*a), inp(*b - nx));
                ts.extend(quote!(#hxu[#sa][#ib] = #sum;));
            } else {
                writes[3] = true;
                let (ia, ib) = (inp(*a - nx), inp(*b - nx));
                if a == b {
                    ts.extend(quote!(#huu[#ia][#ia] = #sum;));
                } else {
                    ts.extend(quote! {
                        #huu[#ia][#ib] = #sum;
                        #huu[#ib][#ia] = #huu[#ia][#ib];
                    });
                }
            }
        }
        (ts, writes)
    }

    /// `dynamics_hessian`, `outputs_hessian` and `constraints_hessian`: the contracted second
    /// derivatives the controller's exact Hessian needs (a second-order adjoint of RK4 calls
    /// the first at every stage point with the stage's adjoint).
    pub(super) fn hessian_fns(&self) -> TokenStream {
        let s = self.spec;
        let nnz = |k: &Kernel| k.roots.len();
        let dh = &self.low.dynamics_hessian;
        let (b, r, w) = self.hessian_body(dh, "state");
        let (xa, ua, pa) = (
            self.arg_used("x", r.x),
            self.arg_used("u", r.u),
            self.arg_used("p", r.p),
        );
        let mu = self.arg_used("mu", w[0]);
        let (hxx, hxu, huu) = (
            self.arg_used("hxx", w[1]),
            self.arg_used("hxu", w[2]),
            self.arg_used("huu", w[3]),
        );
        let nz = s.states.len() + s.inputs.len();
        let (mu_n, hxx_n, hxu_n, huu_n) =
            (self.a("mu"), self.a("hxx"), self.a("hxu"), self.a("huu"));
        let d = doc(&format!(
            "The Hessian of `{mu_n}ᵀ f` in `(x, u)`: `{hxx_n} = ∂²/∂x²` and `{huu_n} = ∂²/∂u²` \
             (both triangles), `{hxu_n} = ∂²/∂x∂u`, from {} structural non-zero second derivatives of \
             the rows of `f` (of {} in the upper triangles), differentiated symbolically from \
             the entries of [`Model::dynamics_jacobian`](tsov_runtime::model::Model::dynamics_jacobian); \
             entries not written are structurally zero.",
            nnz(dh),
            s.states.len() * nz * (nz + 1) / 2
        ));
        let dynamics = quote! {
            #d
            #[allow(clippy::too_many_arguments)]
            fn dynamics_hessian(
                &self,
                #xa: &[f64; NX],
                #ua: &[f64; NU],
                #pa: &[f64; NP],
                #mu: &[f64; NX],
                #hxx: &mut [[f64; NX]; NX],
                #hxu: &mut [[f64; NU]; NX],
                #huu: &mut [[f64; NU]; NU],
            ) {
                #b
            }
        };
        let congruence = self.congruence_fn();
        let fused = self.tangent_congruence_fn();
        let vjp = self.dynamics_vjp_fn();
        let xp = |kernel: &Kernel, method: &str, mult: &str, rows: &str, what: &str| {
            let (b, r, w) = self.hessian_body(kernel, mult);
            let (xa, pa) = (self.arg_used("x", r.x), self.arg_used("p", r.p));
            let mu = self.arg_used("mu", w[0]);
            let hxx = self.arg_used("hxx", w[1]);
            let m = format_ident!("{method}");
            let rows = ident(rows);
            let nx = s.states.len();
            let (mu_n, hxx_n) = (self.a("mu"), self.a("hxx"));
            let d = doc(&format!(
                "`{hxx_n} = Σ_i {mu_n}_i ∂²{what}_i/∂x²` (both triangles), from {} structural \
                 non-zero second derivatives (of {} in the upper triangles), differentiated \
                 symbolically; entries not written are structurally zero.",
                nnz(kernel),
                rows_len(what, s) * nx * (nx + 1) / 2
            ));
            quote! {
                #d
                fn #m(&self, #xa: &[f64; NX], #pa: &[f64; NP], #mu: &[f64; #rows], #hxx: &mut [[f64; NX]; NX]) {
                    #b
                }
            }
        };
        let outputs = xp(
            &self.low.outputs_hessian,
            "outputs_hessian",
            "output",
            "NY",
            "y",
        );
        let constraints = xp(
            &self.low.constraints_hessian,
            "constraints_hessian",
            "constraint",
            "NH",
            "h",
        );
        // Left out, the trait's defaults take central differences of the Jacobian kernels (and
        // the congruence the generic zero-testing product of the dynamics Hessian).
        let keep = |on: bool, ts: TokenStream| if on { ts } else { TokenStream::new() };
        let dynamics = keep(
            self.options.dynamics_hessian,
            quote!(#dynamics #congruence #fused #vjp),
        );
        let rows = keep(self.options.row_hessians, quote!(#outputs #constraints));
        quote!(#dynamics #rows)
    }
}
fn rows_len(what: &str, s: &ModelSpec) -> usize {
    if what == "y" {
        s.outputs.len()
    } else {
        s.constraints.len()
    }
}
