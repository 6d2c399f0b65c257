//! The products of one RK4 stage over the Jacobian tape: the forward tangents
//! (`dynamics_tangent`) and the reverse product (`dynamics_vjp`), each unrolled over the
//! structural non-zeros of `∂f/∂x`.

use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

use super::Emitter;
use crate::literal::doc;
use crate::lower::{Kernel, Target};

impl Emitter<'_> {
    /// `dynamics_tangent`: the Jacobian kernel's tape with the Jacobian entries bound to
    /// locals, then the products `da = f_x ta`, `db = f_x tb + f_u` over the structural
    /// non-zeros only, one `from_fn` per state row (the compiler vectorises the columns).
    pub(super) fn dynamics_tangent_fn(&self) -> TokenStream {
        let s = self.spec;
        let dj = &self.low.dynamics_jacobian;
        let body = self.body(dj);
        let mut ts = body.stmts;
        let (products, reads_t, any_inert, nnz) = self.tangent_products(body.roots);
        ts.extend(products);
        let nx = s.states.len();
        let inert = self.inert_states();
        let (da, db) = (self.a("da"), self.a("db"));
        let r = body.reads;
        let (xa, ua, pa) = (
            self.arg_used("x", r.x),
            self.arg_used("u", r.u),
            self.arg_used("p", r.p),
        );
        let xdot = &self.out_arg(dj, "xdot", |t| matches!(t, Target::Xdot(_)));
        let (ta, tb) = (self.arg_used("ta", reads_t), self.arg_used("tb", reads_t));
        let d = doc(&format!(
            "`f` and its forward-mode tangents `{da} = ∂f/∂x · {ta}` and \
             `{db} = ∂f/∂x · {tb} + ∂f/∂u` (the RK4 stage sensitivities), from the same tape \
             as [`Model::dynamics_jacobian`](tsov_runtime::model::Model::dynamics_jacobian): \
             each row sums only over the {nnz} structural non-zeros of `∂f/∂x` (of {}), \
             as straight-line code.{}",
            nx * nx,
            if any_inert {
                let names: Vec<String> = (0..nx)
                    .filter(|&j| inert[j])
                    .map(|j| format!("`{}`", s.states[j].name))
                    .collect();
                format!(
                    " The columns of `{da}` along the inert states {} (no derivative depends \
                     on them) are zero and not computed.",
                    names.join(", ")
                )
            } else {
                String::new()
            }
        ));
        quote! {
            #d
            fn dynamics_tangent(
                &self,
                #xa: &[f64; NX],
                #ua: &[f64; NU],
                #pa: &[f64; NP],
                #xdot: &mut [f64; NX],
                #ta: &[[f64; NX]; NX],
                #tb: &[[f64; NU]; NX],
                #da: &mut [[f64; NX]; NX],
                #db: &mut [[f64; NU]; NX],
            ) {
                #ts
            }
        }
    }

    /// The statements of [`Emitter::dynamics_tangent_fn`] after the Jacobian kernel's tape
    /// (`exprs`: its roots' expressions): the entries bound to locals, `xdot` written, the
    /// products. Also returns whether `ta`/`tb` are read, whether inert columns are
    /// skipped, and the structural non-zeros of `∂f/∂x`.
    pub(super) fn tangent_products(
        &self,
        exprs: Vec<TokenStream>,
    ) -> (TokenStream, bool, bool, usize) {
        let s = self.spec;
        let dj = &self.low.dynamics_jacobian;
        let mut ts = TokenStream::new();
        let (nx, nu) = (s.states.len(), s.inputs.len());
        // Local names of the Jacobian entries: `jx_i_m`, `ju_i_l` (state/input indices),
        // with a prefix no spec name starts with.
        let taken = |pre: &str| self.name_taken(pre);
        let (px, pu) = if taken("jx_") || taken("ju_") {
            ("jac_x_", "jac_u_")
        } else {
            ("jx_", "ju_")
        };
        let mut fx: Vec<Vec<(usize, Ident)>> = vec![Vec::new(); nx];
        let mut fu: Vec<Vec<(usize, Ident)>> = vec![Vec::new(); nx];
        for ((t, _), e) in dj.roots.iter().zip(exprs) {
            match *t {
                Target::Jx(i, m) => {
                    let name = format_ident!("{px}{i}_{m}");
                    ts.extend(quote!(let #name = #e;));
                    fx[i].push((m, name));
                }
                Target::Ju(i, l) => {
                    let name = format_ident!("{pu}{i}_{l}");
                    ts.extend(quote!(let #name = #e;));
                    fu[i].push((l, name));
                }
                other => {
                    let t = self.target(other);
                    ts.extend(quote!(#t = #e;));
                }
            }
        }
        let (ta, tb, da, db) = (self.a("ta"), self.a("tb"), self.a("da"), self.a("db"));
        // Columns of `da` along inert states (no derivative depends on them) are f_x e_j = 0:
        // written as zeros, not computed (`Model::INERT_STATES`; the integrator skips them).
        let inert = self.inert_states();
        // Only when some row has a product to skip (else the constant would be unused).
        let any_inert = inert.iter().any(|&b| b) && fx.iter().any(|row| !row.is_empty());
        if any_inert {
            ts.extend(quote!(const INERT: [bool; NX] = [#(#inert),*];));
        }
        let st = |i: usize| self.index("state", &s.states[i].name);
        let inp = |i: usize| self.index("input", &s.inputs[i].name);
        let mut reads_t = false;
        for i in 0..nx {
            let si = st(i);
            if fx[i].is_empty() {
                ts.extend(quote!(#da[#si] = [0.0; NX]; #db[#si] = [0.0; NU];));
            } else {
                reads_t = true;
                let terms_a = fx[i].iter().map(|(m, c)| {
                    let sm = st(*m);
                    quote!(#c * #ta[#sm][j])
                });
                let terms_b = fx[i].iter().map(|(m, c)| {
                    let sm = st(*m);
                    quote!(#c * #tb[#sm][j])
                });
                let row_a = if any_inert {
                    quote!(if INERT[j] { 0.0 } else { #(#terms_a)+* })
                } else {
                    quote!(#(#terms_a)+*)
                };
                ts.extend(quote! {
                    #da[#si] = core::array::from_fn(|j| #row_a);
                    #db[#si] = core::array::from_fn(|j| #(#terms_b)+*);
                });
            }
            for (l, c) in &fu[i] {
                let sl = inp(*l);
                ts.extend(quote!(#db[#si][#sl] += #c;));
            }
        }
        let _ = nu;
        let nnz: usize = fx.iter().map(Vec::len).sum();
        (ts, reads_t, any_inert, nnz)
    }

    /// `dynamics_vjp`: the Jacobian kernel's tape (without the input columns) with the
    /// entries of `∂f/∂x` bound to locals, then `xbar = (∂f/∂x)ᵀ mu` column by column over
    /// the structural non-zeros only, each sum in increasing row order (the exact Hessian's
    /// reverse sweep through one RK4 stage; the trait's default multiplies the dense
    /// Jacobian in the same order).
    pub(super) fn dynamics_vjp_fn(&self) -> TokenStream {
        let s = self.spec;
        let nx = s.states.len();
        let dj = Kernel {
            roots: self
                .low
                .dynamics_jacobian
                .roots
                .iter()
                .filter(|(t, _)| !matches!(t, Target::Ju(..)))
                .copied()
                .collect(),
        };
        let body = self.body(&dj);
        let mut ts = body.stmts;
        let px = if self.name_taken("jx_") {
            "jac_x_"
        } else {
            "jx_"
        };
        // Per column `m` of `∂f/∂x`: its structural non-zeros `(row, local)`.
        let mut cols: Vec<Vec<(usize, Ident)>> = vec![Vec::new(); nx];
        for ((t, _), e) in dj.roots.iter().zip(body.roots) {
            match *t {
                Target::Jx(i, m) => {
                    let name = format_ident!("{px}{i}_{m}");
                    ts.extend(quote!(let #name = #e;));
                    cols[m].push((i, name));
                }
                other => {
                    let t = self.target(other);
                    ts.extend(quote!(#t = #e;));
                }
            }
        }
        let (mu, xbar) = (self.a("mu"), self.a("xbar"));
        let st = |i: usize| self.index("state", &s.states[i].name);
        let mut reads_mu = false;
        for (m, col) in cols.iter_mut().enumerate() {
            col.sort_by_key(|(i, _)| *i);
            let sm = st(m);
            if col.is_empty() {
                ts.extend(quote!(#xbar[#sm] = 0.0;));
            } else {
                reads_mu = true;
                let terms = col.iter().map(|(i, c)| {
                    let si = st(*i);
                    quote!(#c * #mu[#si])
                });
                ts.extend(quote!(#xbar[#sm] = #(#terms)+*;));
            }
        }
        let r = body.reads;
        let (xa, ua, pa) = (
            self.arg_used("x", r.x),
            self.arg_used("u", r.u),
            self.arg_used("p", r.p),
        );
        let xdot = &self.out_arg(&dj, "xdot", |t| matches!(t, Target::Xdot(_)));
        let mu = self.arg_used("mu", reads_mu);
        let nnz: usize = cols.iter().map(Vec::len).sum();
        let d = doc(&format!(
            "`{xdot} = f` and `{xbar} = (∂f/∂x)ᵀ {mu_n}` (the exact Hessian's adjoint of one RK4 \
             stage), from the tape of \
             [`Model::dynamics_jacobian`](tsov_runtime::model::Model::dynamics_jacobian): each \
             entry sums only over the {nnz} structural non-zeros of `∂f/∂x` (of {}), in \
             increasing row order, as straight-line code.",
            nx * nx,
            xbar = self.a("xbar"),
            mu_n = self.a("mu"),
        ));
        quote! {
            #d
            fn dynamics_vjp(
                &self,
                #xa: &[f64; NX],
                #ua: &[f64; NU],
                #pa: &[f64; NP],
                #mu: &[f64; NX],
                #xdot: &mut [f64; NX],
                #xbar: &mut [f64; NX],
            ) {
                #ts
            }
        }
    }
}
