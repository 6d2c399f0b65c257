//! The exact Hessian's stage congruence `acc += Tᵀ ∇²(muᵀ f) T`, unrolled over the
//! structural non-zeros of the dynamics Hessian and of the stage tangents.

use std::collections::BTreeSet;

use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

use super::Emitter;
use crate::literal::{doc, usize_tokens};
use crate::lower::{Kernel, Target};
use crate::sparsity::{TangentColumns, tangent_columns_of};

/// What the parts of the congruence share: the structure of `H` and the local names.
struct Congruence<'e, 'a> {
    em: &'e Emitter<'a>,
    nx: usize,
    nu: usize,
    /// Structural non-zeros of `H` in `z = (x, u)`, upper triangle.
    nz: BTreeSet<(usize, usize)>,
    inert: Vec<bool>,
    /// Prefix of the `(H T)_a` locals, one no spec name starts with.
    pre: &'static str,
    /// The non-inert states' indices (the columns the products run over).
    cols: Vec<TokenStream>,
    /// Whether some state is inert (the products run over `cols`, not all of `NX`).
    compact: bool,
    /// The name of the table of `cols`.
    cols_name: Ident,
}

/// The products as they are written, and what they read.
#[derive(Default)]
struct Products {
    ts: TokenStream,
    /// The column table `cols` is read.
    cols_used: bool,
    /// `ta`/`tb` are read.
    reads_t: bool,
}

impl<'e, 'a> Congruence<'e, 'a> {
    fn new(em: &'e Emitter<'a>) -> Self {
        let s = em.spec;
        let nx = s.states.len();
        let mut nz: BTreeSet<(usize, usize)> = BTreeSet::new();
        for (t, _) in &em.low.dynamics_hessian.roots {
            if let Target::Fzz(_, a, b) = *t {
                nz.insert((a.min(b), a.max(b)));
            }
        }
        let inert = em.inert_states();
        let pre = if em.name_taken("ht") {
            "stage_ht"
        } else {
            "ht"
        };
        let cols: Vec<TokenStream> = (0..nx).filter(|&j| !inert[j]).map(|j| em.st(j)).collect();
        Congruence {
            em,
            nx,
            nu: s.inputs.len(),
            nz,
            inert,
            pre,
            compact: cols.len() < nx,
            cols,
            cols_name: format_ident!("{pre}_cols"),
        }
    }

    fn has(&self, a: usize, b: usize) -> bool {
        self.nz.contains(&(a.min(b), a.max(b)))
    }

    /// The local holding `H_ab` (`b` a state or, from `nx` on, an input).
    fn entry(&self, a: usize, b: usize) -> TokenStream {
        let (hxx, hxu) = (self.em.a("hxx"), self.em.a("hxu"));
        let sa = self.em.st(a);
        if b < self.nx {
            let sb = self.em.st(b);
            quote!(#hxx[#sa][#sb])
        } else {
            let ib = self.em.inp(b - self.nx);
            quote!(#hxu[#sa][#ib])
        }
    }

    /// `(H T)_a` over the state directions.
    fn vx(&self, a: usize) -> Ident {
        format_ident!("{}x_{a}", self.pre)
    }

    /// `(H T)_a` over the input directions.
    fn vu(&self, a: usize) -> Ident {
        format_ident!("{}u_{a}", self.pre)
    }

    /// `(H T)_a` for the state rows `a` with curvature (returned): `vx_a` over the state
    /// directions, `vu_a` over the input directions. With inert states, `(H T)_a` runs over
    /// the other states' columns only (`cols`): an inert column of `ta` is zero in every row
    /// with curvature, so the skipped terms are exact zeros.
    fn curvature_rows(&self, p: &mut Products) -> Vec<usize> {
        let (nx, nu) = (self.nx, self.nu);
        let (ta, tb) = (self.em.a("ta"), self.em.a("tb"));
        let cols_name = &self.cols_name;
        let ncols = usize_tokens(self.cols.len());
        let mut live = Vec::new();
        for a in 0..nx {
            let bx: Vec<usize> = (0..nx).filter(|&b| self.has(a, b)).collect();
            let bu: Vec<usize> = (0..nu).filter(|&l| self.has(a, nx + l)).collect();
            if bx.is_empty() && bu.is_empty() {
                continue;
            }
            live.push(a);
            let (vx, vu) = (self.vx(a), self.vu(a));
            let tx = bx.iter().map(|&b| {
                let (e, sb) = (self.entry(a, b), self.em.st(b));
                quote!(#e * #ta[#sb][j])
            });
            let tu = bx.iter().map(|&b| {
                let (e, sb) = (self.entry(a, b), self.em.st(b));
                quote!(#e * #tb[#sb][j])
            });
            let m = if bu.is_empty() { quote!() } else { quote!(mut) };
            if bx.is_empty() {
                let w = if self.compact {
                    quote!(#ncols)
                } else {
                    quote!(NX)
                };
                p.ts.extend(quote!(let #vx = [0.0; #w]; let #m #vu = [0.0; NU];));
            } else {
                p.reads_t = true;
                let vx_def = if self.compact {
                    p.cols_used = true;
                    quote! {
                        let #vx: [f64; #ncols] = core::array::from_fn(|c| {
                            let j = #cols_name[c];
                            #(#tx)+*
                        });
                    }
                } else {
                    quote!(let #vx: [f64; NX] = core::array::from_fn(|j| #(#tx)+*);)
                };
                p.ts.extend(quote! {
                    #vx_def
                    let #m #vu: [f64; NU] = core::array::from_fn(|j| #(#tu)+*);
                });
            }
            for &l in &bu {
                let (e, il) = (self.entry(a, nx + l), self.em.inp(l));
                p.ts.extend(quote!(#vu[#il] += #e;));
            }
        }
        live
    }

    /// `T_aᵀ (H T)_a` into the non-inert state rows of `axx` and `axu`, over the rows `a`
    /// (of `live`) whose tangent entry can be non-zero (a skipped term is an exact zero);
    /// the inert columns of `axx` stay zero.
    fn state_rows(&self, live: &[usize], tc: &TangentColumns, p: &mut Products) {
        let (ta, axx, axu) = (self.em.a("ta"), self.em.a("axx"), self.em.a("axu"));
        let cols_name = &self.cols_name;
        let t_x = |a: usize, r: usize| tc.col_x[r].is_none_or(|c| tc.s[a][c]);
        for r in (0..self.nx).filter(|&r| !self.inert[r]) {
            let sr = self.em.st(r);
            let idx = if self.compact { quote!(c) } else { quote!(j) };
            let rows: Vec<usize> = live.iter().copied().filter(|&a| t_x(a, r)).collect();
            if rows.is_empty() {
                continue;
            }
            let px = rows.iter().map(|&a| {
                let (sa, vx) = (self.em.st(a), self.vx(a));
                quote!(#ta[#sa][#sr] * #vx[#idx])
            });
            let pu = rows.iter().map(|&a| {
                let (sa, vu) = (self.em.st(a), self.vu(a));
                quote!(#ta[#sa][#sr] * #vu[j])
            });
            if self.compact {
                p.cols_used = true;
                // `a = a + t` with one term is `a += t` (clippy's `assign_op_pattern`).
                let update = if rows.len() == 1 {
                    quote!(#axx[#sr][j] += #(#px)+*;)
                } else {
                    quote!(#axx[#sr][j] = #axx[#sr][j] + #(#px)+*;)
                };
                p.ts.extend(quote! {
                    for (c, &j) in #cols_name.iter().enumerate() {
                        #update
                    }
                });
            } else {
                p.ts.extend(quote! {
                    #axx[#sr] = core::array::from_fn(|j| #axx[#sr][j] + #(#px)+*);
                });
            }
            p.ts.extend(quote! {
                #axu[#sr] = core::array::from_fn(|j| #axu[#sr][j] + #(#pu)+*);
            });
        }
    }

    /// The input rows of `auu`: `Σ_a tb_aᵀ (H T)_a` over the rows `a` (of `live`) whose
    /// tangent entry can be non-zero, plus, when `H` has input rows, the input row of `H T`
    /// itself (`Σ_b hxu[b][r] tb[b] + huu[r]`).
    fn input_rows(&self, live: &[usize], tc: &TangentColumns, input_rows: bool, p: &mut Products) {
        let (nx, nu) = (self.nx, self.nu);
        let (tb, hxu, huu, auu) = (
            self.em.a("tb"),
            self.em.a("hxu"),
            self.em.a("huu"),
            self.em.a("auu"),
        );
        let t_u = |a: usize, l: usize| tc.s[a][tc.col_u[l]];
        for r in 0..nu {
            let ir = self.em.inp(r);
            let mut terms: Vec<TokenStream> = live
                .iter()
                .filter(|&&a| t_u(a, r))
                .map(|&a| {
                    let (sa, vu) = (self.em.st(a), self.vu(a));
                    quote!(#tb[#sa][#ir] * #vu[j])
                })
                .collect();
            if input_rows {
                for b in (0..nx).filter(|&b| self.has(b, nx + r)) {
                    let sb = self.em.st(b);
                    p.reads_t = true;
                    terms.push(quote!(#hxu[#sb][#ir] * #tb[#sb][j]));
                }
                for l in (0..nu).filter(|&l| self.has(nx + r, nx + l)) {
                    let il = self.em.inp(l);
                    terms.push(quote!(if j == #il { #huu[#ir][#il] } else { 0.0 }));
                }
            }
            if !terms.is_empty() {
                p.ts.extend(quote! {
                    #auu[#ir] = core::array::from_fn(|j| #auu[#ir][j] + #(#terms)+*);
                });
            }
        }
    }
}

impl Emitter<'_> {
    /// `dynamics_hessian_congruence`: the exact Hessian's stage kernel `acc += Tᵀ H T`, with
    /// the entries of `H = ∇²(muᵀ f)` as locals (from [`Emitter::hessian_body`], the same
    /// tape as `dynamics_hessian`) and the congruence unrolled over their structural
    /// non-zeros: `(H T)_a = Σ_b H_ab T_b` only for the state rows `a` with curvature
    /// (rows of literal width, so the compiler vectorises them), then `T_aᵀ (H T)_a` into
    /// the rows of the non-inert states (an inert state's row of `T` is zero in every row
    /// with curvature). The runtime's default does the same with a zero test per entry.
    pub(super) fn congruence_fn(&self) -> TokenStream {
        let s = self.spec;
        let (body, r, w) = self.hessian_body(&self.low.dynamics_hessian, "state");
        let (ts, live, reads_t, writes) = self.congruence_products(body, w);
        let (xa, ua, pa) = (
            self.arg_used("x", r.x),
            self.arg_used("u", r.u),
            self.arg_used("p", r.p),
        );
        let mu = self.arg_used("mu", w[0]);
        let (ta, tb) = (self.arg_used("ta", reads_t), self.arg_used("tb", reads_t));
        let (axx, axu, auu) = (
            self.arg_used("axx", writes),
            self.arg_used("axu", writes),
            self.arg_used("auu", writes),
        );
        let rows: Vec<String> = live
            .iter()
            .map(|&a| format!("`{}`", s.states[a].name))
            .collect();
        let d = doc(&format!(
            "`{axx_n} += Tᵀ ∇²(muᵀ f) T` and its `{axu_n}`, `{auu_n}` blocks for the stage tangent \
             `T = [[ta, tb], [0, I]]` (the exact Hessian's kernel per RK4 stage): the second \
             derivatives of \
             [`Model::dynamics_hessian`](tsov_runtime::model::Model::dynamics_hessian) as \
             locals, `(H T)_a` only for the {} state rows with curvature ({}), as straight-line \
             code.",
            live.len(),
            if rows.is_empty() {
                "none".to_string()
            } else {
                rows.join(", ")
            },
            axx_n = self.a("axx"),
            axu_n = self.a("axu"),
            auu_n = self.a("auu"),
        ));
        quote! {
            #d
            #[allow(clippy::too_many_arguments)]
            fn dynamics_hessian_congruence(
                &self,
                #xa: &[f64; NX],
                #ua: &[f64; NU],
                #pa: &[f64; NP],
                #mu: &[f64; NX],
                #ta: &[[f64; NX]; NX],
                #tb: &[[f64; NU]; NX],
                #axx: &mut [[f64; NX]; NX],
                #axu: &mut [[f64; NU]; NX],
                #auu: &mut [[f64; NU]; NU],
            ) {
                #ts
            }
        }
    }

    /// `dynamics_tangent_congruence`: [`Emitter::congruence_fn`] and
    /// [`Emitter::dynamics_tangent_fn`] at one stage point over one tape, the union of the
    /// Hessian's and the Jacobian's (their common subexpressions, e.g. a `sincos` of the
    /// heading, evaluated once). Every root is the same expression as in the two kernels, so
    /// the results are theirs bit for bit.
    pub(super) fn tangent_congruence_fn(&self) -> TokenStream {
        let (dh, dj) = (&self.low.dynamics_hessian, &self.low.dynamics_jacobian);
        let union = Kernel {
            roots: dh.roots.iter().chain(&dj.roots).copied().collect(),
        };
        let body = self.body(&union);
        let mut exprs = body.roots;
        let jac_exprs = exprs.split_off(dh.roots.len());
        let mut tape = body.stmts;
        let (entries, w) = self.hessian_entries(dh, exprs, "state");
        tape.extend(entries);
        let (mut ts, _, reads_tc, writes) = self.congruence_products(tape, w);
        let (products, reads_tt, _, _) = self.tangent_products(jac_exprs);
        ts.extend(products);
        let r = body.reads;
        let (xa, ua, pa) = (
            self.arg_used("x", r.x),
            self.arg_used("u", r.u),
            self.arg_used("p", r.p),
        );
        let mu = self.arg_used("mu", w[0]);
        let reads_t = reads_tc || reads_tt;
        let (ta, tb) = (self.arg_used("ta", reads_t), self.arg_used("tb", reads_t));
        let xdot = &self.out_arg(dj, "xdot", |t| matches!(t, Target::Xdot(_)));
        let (da, db) = (self.a("da"), self.a("db"));
        let (axx, axu, auu) = (
            self.arg_used("axx", writes),
            self.arg_used("axu", writes),
            self.arg_used("auu", writes),
        );
        let d = doc(
            "[`Model::dynamics_hessian_congruence`](tsov_runtime::model::Model::dynamics_hessian_congruence) \
             and [`Model::dynamics_tangent`](tsov_runtime::model::Model::dynamics_tangent) at \
             one stage point, from one tape (the union of the second and first derivatives' \
             tapes, their common subexpressions evaluated once): the same statements as the \
             two kernels, so the same values.",
        );
        quote! {
            #d
            #[allow(clippy::too_many_arguments)]
            fn dynamics_tangent_congruence(
                &self,
                #xa: &[f64; NX],
                #ua: &[f64; NU],
                #pa: &[f64; NP],
                #mu: &[f64; NX],
                #ta: &[[f64; NX]; NX],
                #tb: &[[f64; NU]; NX],
                #xdot: &mut [f64; NX],
                #da: &mut [[f64; NX]; NX],
                #db: &mut [[f64; NU]; NX],
                #axx: &mut [[f64; NX]; NX],
                #axu: &mut [[f64; NU]; NX],
                #auu: &mut [[f64; NU]; NU],
            ) {
                #ts
            }
        }
    }

    /// The statements of [`Emitter::congruence_fn`] after a tape `body` that binds the
    /// dynamics Hessian's entries (as [`Emitter::hessian_body`] does, which wrote `w`): the
    /// entry arrays, the body, then the products. Also returns the state rows with
    /// curvature, whether `ta`/`tb` are read and whether the accumulators are written.
    fn congruence_products(
        &self,
        body: TokenStream,
        w: [bool; 4],
    ) -> (TokenStream, Vec<usize>, bool, bool) {
        let cg = Congruence::new(self);
        let (nx, nu) = (cg.nx, cg.nu);
        let (hxx, hxu, huu) = (self.a("hxx"), self.a("hxu"), self.a("huu"));
        let mut ts = TokenStream::new();
        // The entry locals, written by the shared Hessian body (unwritten entries stay 0.0 and
        // are never read below).
        if w[1] {
            ts.extend(quote!(let mut #hxx = [[0.0; NX]; NX];));
        }
        if w[2] {
            ts.extend(quote!(let mut #hxu = [[0.0; NU]; NX];));
        }
        if w[3] {
            ts.extend(quote!(let mut #huu = [[0.0; NU]; NU];));
        }
        ts.extend(body);
        // The products, after the column table if they read it (a spec whose states are all
        // inert has no curvature rows and no table).
        let mut p = Products::default();
        let live = cg.curvature_rows(&mut p);
        // The stage tangents of the RK4 recursion from `[I | 0]` have the structural zeros of
        // the fused kernel's sensitivities (`tangent_columns`).
        let tc = tangent_columns_of(self.low, nx, nu);
        let input_rows = (0..nu).any(|l| (0..nx + nu).any(|b| cg.has(nx + l, b)));
        if !live.is_empty() {
            p.reads_t = true;
            cg.state_rows(&live, &tc, &mut p);
        }
        cg.input_rows(&live, &tc, input_rows, &mut p);
        let writes = !live.is_empty() || input_rows;
        if p.cols_used {
            let (cols_name, cols) = (&cg.cols_name, &cg.cols);
            ts.extend(quote!(let #cols_name = [#(#cols),*];));
        }
        ts.extend(p.ts);
        (ts, live, p.reads_t, writes)
    }
}
