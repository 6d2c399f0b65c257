//! The fused RK4 kernel with forward sensitivities (`Model::rk4_sensitivities`).
//!
//! Per substep the four nominal stages come first, then the sensitivity columns, one at a
//! time through the four stages; [`Rk4`] holds what both need (the tape's roots, the
//! structural non-zeros and the compact columns of [`crate::sparsity`]) and writes each part.

use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

use super::Emitter;
use crate::literal::{doc, f64_tokens, usize_tokens};
use crate::lower::Target;
use crate::sparsity::{TangentColumns, tangent_columns_of};

/// The kernel's locals, all with one prefix no spec name starts with.
struct Locals {
    /// The state, updated in place (also the argument).
    x: Ident,
    /// The substep length (argument).
    h: Ident,
    /// The number of substeps (argument).
    n: Ident,
    /// The output `∂x⁺/∂x` (argument).
    a: Ident,
    /// The output `∂x⁺/∂u` (argument).
    b: Ident,
    /// The compact sensitivity matrix `S`.
    s: Ident,
    /// A column's tangent at the next stage.
    t: Ident,
    /// The stage point.
    xs: Ident,
    /// A stage's derivative `f`.
    k: Ident,
    /// A stage's Jacobian values, inside the tape's block.
    j: Ident,
    /// A column's stage derivative.
    d: Ident,
    /// The weighted sum of the nominal stage derivatives.
    ax: Ident,
    /// A column's weighted sum of its stage derivatives.
    asum: Ident,
    /// `h / 6`.
    wt: Ident,
    /// `h / 2`.
    c: Ident,
    /// Whether this is the first substep (the first stage's tangent is `[I | 0]`).
    id: Ident,
    /// The substep index.
    sub: Ident,
    /// The four stages' Jacobian values, `j0`..`j3`.
    js: Vec<Ident>,
}

/// What the parts of the fused kernel share.
struct Rk4<'e, 'a> {
    em: &'e Emitter<'a>,
    l: Locals,
    tc: TangentColumns,
    nx: usize,
    nu: usize,
    /// The tape of `dynamics_jacobian`: its `let`s.
    stmts: TokenStream,
    /// The tape's root of every row of `f`.
    xdot: Vec<TokenStream>,
    /// The tape's roots of the structural non-zeros of the Jacobians, in root order.
    jac: Vec<TokenStream>,
    /// Per row `i`: `(m, position in jac)` of each structural non-zero of `∂f/∂x`.
    fx: Vec<Vec<(usize, usize)>>,
    /// Per row `i`: `(l, position in jac)` of each structural non-zero of `∂f/∂u`.
    fu: Vec<Vec<(usize, usize)>>,
    /// Per compact column: the rows where a stage derivative can be non-zero.
    rows_d: Vec<Vec<usize>>,
    /// Whether the tape reads the state (else the stage point is never read).
    reads_x: bool,
    reads_u: bool,
    reads_p: bool,
}

fn idx(k: usize) -> TokenStream {
    usize_tokens(k)
}

impl<'e, 'a> Rk4<'e, 'a> {
    fn new(em: &'e Emitter<'a>) -> Self {
        let s = em.spec;
        let dj = &em.low.dynamics_jacobian;
        let body = em.body(dj);
        let (nx, nu) = (s.states.len(), s.inputs.len());
        let mut xdot: Vec<TokenStream> = vec![quote!(0.0); nx];
        let mut fx: Vec<Vec<(usize, usize)>> = vec![Vec::new(); nx];
        let mut fu: Vec<Vec<(usize, usize)>> = vec![Vec::new(); nx];
        let mut jac: Vec<TokenStream> = Vec::new();
        for ((t, _), e) in dj.roots.iter().zip(body.roots) {
            match *t {
                Target::Xdot(i) => xdot[i] = e,
                Target::Jx(i, m) => {
                    fx[i].push((m, jac.len()));
                    jac.push(e);
                }
                Target::Ju(i, l) => {
                    fu[i].push((l, jac.len()));
                    jac.push(e);
                }
                _ => {}
            }
        }
        // Local prefix no spec name starts with (the tape's names live in their own block,
        // but the arguments `u`, `p` it reads must not be shadowed by ours).
        let pre = ["rk_", "rk4_", "fused_rk_"]
            .into_iter()
            .find(|p| !em.name_taken(p))
            .unwrap_or("fused_rk4_kernel_");
        let l = |name: &str| format_ident!("{pre}{name}");
        let l = Locals {
            x: l("x"),
            h: l("h"),
            n: l("n"),
            a: l("a"),
            b: l("b"),
            s: l("s"),
            t: l("t"),
            xs: l("xs"),
            k: l("k"),
            j: l("j"),
            d: l("d"),
            ax: l("ax"),
            asum: l("as"),
            wt: l("wt"),
            c: l("c"),
            id: l("id"),
            sub: l("sub"),
            js: (0..4).map(|k| l(&format!("j{k}"))).collect(),
        };
        let tc = tangent_columns_of(em.low, nx, nu);
        let rows_d = (0..tc.nc)
            .map(|c| (0..nx).filter(|&i| tc.d[i][c]).collect())
            .collect();
        Rk4 {
            em,
            l,
            tc,
            nx,
            nu,
            stmts: body.stmts,
            xdot,
            jac,
            fx,
            fu,
            rows_d,
            reads_x: body.reads.x,
            reads_u: body.reads.u,
            reads_p: body.reads.p,
        }
    }

    fn st(&self, i: usize) -> TokenStream {
        self.em.index("state", &self.em.spec.states[i].name)
    }

    /// One entry of a stage derivative, `d[i][c] = Σ_m f_x[i][m] T[m][c] (+ f_u[i][c])`, at
    /// stage `k` with the stage's Jacobian values `j`, summing only the products whose
    /// tangent entry can be non-zero, in the order of the generic recursion (which adds the
    /// others' zeros). Outside the entries a stage derivative can reach, every stage tangent
    /// is `S` itself (`S + c·0`, the same value up to the sign of a zero), so those are read
    /// from `S`, the others from the column's tangent of the previous stage.
    fn entry(&self, i: usize, c: usize, j: &Ident, k: usize) -> TokenStream {
        let (tc, lt, ls) = (&self.tc, &self.l.t, &self.l.s);
        let terms: Vec<TokenStream> = self.fx[i]
            .iter()
            .filter(|(m, _)| tc.s[*m][c])
            .map(|(m, kk)| {
                let (sm, cc, kk) = (self.st(*m), idx(c), idx(*kk));
                if k > 0 && tc.d[*m][c] {
                    quote!(#j[#kk] * #lt[#sm])
                } else {
                    quote!(#j[#kk] * #ls[#sm][#cc])
                }
            })
            .collect();
        let input = self.fu[i]
            .iter()
            .find(|(l, _)| tc.col_u[*l] == c)
            .map(|(_, kk)| {
                let kk = idx(*kk);
                quote!(#j[#kk])
            });
        match (terms.is_empty(), input) {
            (false, None) => quote!(#(#terms)+*),
            (false, Some(e)) => quote!(#(#terms)+* + #e),
            (true, Some(e)) => e,
            // Not reached: an entry of `d` comes from a tangent or an input.
            (true, None) => quote!(0.0),
        }
    }

    /// [`Rk4::entry`] at `T = [I | 0]` (the first stage of the first substep): the
    /// Jacobian's entry itself.
    fn id_entry(&self, i: usize, c: usize, j: &Ident) -> TokenStream {
        let tc = &self.tc;
        let e = if c < tc.col_u.first().copied().unwrap_or(tc.nc) {
            self.fx[i]
                .iter()
                .find(|(m, _)| tc.col_x[*m] == Some(c))
                .map(|(_, k)| *k)
        } else {
            self.fu[i]
                .iter()
                .find(|(l, _)| tc.col_u[*l] == c)
                .map(|(_, k)| *k)
        };
        match e {
            Some(k) => {
                let k = idx(k);
                quote!(#j[#k])
            }
            None => quote!(0.0),
        }
    }

    /// Whether column `c`'s first stage differs at the identity tangent (where it changes
    /// nothing, no product with a tangent, the kernel has no branch).
    fn id_differs(&self, c: usize) -> bool {
        let j0 = &self.l.js[0];
        self.rows_d[c]
            .iter()
            .any(|&i| self.id_entry(i, c, j0).to_string() != self.entry(i, c, j0, 0).to_string())
    }

    fn uses_id(&self) -> bool {
        (0..self.tc.nc).any(|c| self.id_differs(c))
    }

    /// The nominal stages: each one's point, derivative and Jacobian tape (kept in
    /// `j0`..`j3`). The sensitivities do not feed back into them, so the columns are
    /// propagated afterwards, one at a time.
    fn stages(&self) -> TokenStream {
        let l = &self.l;
        let (lax, lk, lxs, lx, lc, lh, lj) = (&l.ax, &l.k, &l.xs, &l.x, &l.c, &l.h, &l.j);
        let nj = usize_tokens(self.jac.len());
        let lj_bind = if self.jac.is_empty() {
            format_ident!("_{lj}")
        } else {
            lj.clone()
        };
        let bind_x = if self.reads_x {
            let xa = self.em.a("x");
            quote!(let #xa: &[f64; NX] = &#lxs;)
        } else {
            TokenStream::new()
        };
        let (stmts, xdot, jac) = (&self.stmts, &self.xdot, &self.jac);
        let mut stages = TokenStream::new();
        for (k, wt) in [1.0, 2.0, 2.0, 1.0].into_iter().enumerate() {
            let mut body = TokenStream::new();
            for i in 0..self.nx {
                let (si, ii) = (self.st(i), idx(i));
                if k == 0 {
                    body.extend(quote!(#lax[#si] = #lk[#ii];));
                } else {
                    let wt = f64_tokens(wt);
                    body.extend(quote!(#lax[#si] += #wt * #lk[#ii];));
                }
            }
            if k < 3 && self.reads_x {
                let c = if k < 2 { quote!(#lc) } else { quote!(#lh) };
                for i in 0..self.nx {
                    let (si, ii) = (self.st(i), idx(i));
                    body.extend(quote!(#lxs[#si] = #lx[#si] + #c * #lk[#ii];));
                }
            }
            let tape = quote! {
                let (#lk, #lj_bind): ([f64; NX], [f64; #nj]) = {
                    #bind_x
                    #stmts
                    ([#(#xdot),*], [#(#jac),*])
                };
            };
            let jk = &l.js[k];
            if jac.is_empty() {
                stages.extend(quote!({ #tape #body }));
            } else {
                stages.extend(quote! {
                    let #jk: [f64; #nj] = {
                        #tape
                        #body
                        #lj
                    };
                });
            }
        }
        stages
    }

    /// Each sensitivity column through the four stages: its rows of the stage derivative
    /// `d`, the weighted sum `as` and the next tangent `t`, a few values at a time, so that
    /// they stay in registers instead of the whole of `S`, the sums and the tangents being
    /// live at once. The operations per entry are those of the row-wise recursion, in the
    /// same order. Also returns whether some column reads its tangent.
    fn columns(&self, uses_id: bool) -> (TokenStream, bool) {
        let mut columns = TokenStream::new();
        let mut tangents = false;
        // Columns with the same rows go next to each other, so that the compiler can pair
        // their identical operations into packed ones.
        let mut order: Vec<usize> = (0..self.tc.nc).collect();
        order.sort_by_key(|&c| (self.rows_d[c].clone(), c));
        for c in order {
            let rows = &self.rows_d[c];
            if rows.is_empty() {
                continue;
            }
            // The next stage reads the tangent only where a row depends on a state whose
            // entry a stage derivative reaches (elsewhere the tangent is `S`).
            let reads_tc = rows
                .iter()
                .any(|&i| self.fx[i].iter().any(|(m, _)| self.tc.d[*m][c]));
            tangents |= reads_tc;
            let body = self.column(c, rows, uses_id && self.id_differs(c), reads_tc);
            columns.extend(quote!({ #body }));
        }
        (columns, tangents)
    }

    /// The statements of column `c` (stage-derivative rows `rows`): `id` when its first
    /// stage branches on the identity tangent, `reads_tc` when a stage reads its tangent.
    fn column(&self, c: usize, rows: &[usize], id: bool, reads_tc: bool) -> TokenStream {
        let l = &self.l;
        let (ld, las, lid, lt, ls, lc, lh, lwt) =
            (&l.d, &l.asum, &l.id, &l.t, &l.s, &l.c, &l.h, &l.wt);
        let cc = idx(c);
        let mut body = TokenStream::new();
        for (k, jk) in l.js.iter().enumerate() {
            let row_of = |f: &dyn Fn(usize) -> TokenStream| {
                let entries =
                    (0..self.nx).map(|i| if rows.contains(&i) { f(i) } else { quote!(0.0) });
                quote!([#(#entries),*])
            };
            let general = row_of(&|i| self.entry(i, c, jk, k));
            if k == 0 && id {
                let id = row_of(&|i| self.id_entry(i, c, jk));
                body.extend(quote!(let #ld: [f64; NX] = if #lid { #id } else { #general };));
            } else {
                body.extend(quote!(let #ld: [f64; NX] = #general;));
            }
            // The first stage starts the weighted sums (`0 + 1·d` is `d` up to the sign of a
            // zero), the others add to them.
            if k == 0 {
                body.extend(quote!(let mut #las = #ld;));
            } else {
                for &i in rows {
                    let si = self.st(i);
                    if k == 3 {
                        body.extend(quote!(#las[#si] += #ld[#si];));
                    } else {
                        body.extend(quote!(#las[#si] += 2.0 * #ld[#si];));
                    }
                }
            }
            if k < 3 && reads_tc {
                let cst = if k < 2 { quote!(#lc) } else { quote!(#lh) };
                let entries = (0..self.nx).map(|i| {
                    if rows.contains(&i) {
                        let si = self.st(i);
                        quote!(#ls[#si][#cc] + #cst * #ld[#si])
                    } else {
                        quote!(0.0)
                    }
                });
                body.extend(quote!(let #lt: [f64; NX] = [#(#entries),*];));
            }
        }
        for &i in rows {
            let si = self.st(i);
            body.extend(quote!(#ls[#si][#cc] += #lwt * #las[#si];));
        }
        body
    }

    /// `S = [I | 0]` in compact columns.
    fn identity_rows(&self) -> TokenStream {
        let col_x = &self.tc.col_x;
        let rows = (0..self.nx).map(|i| {
            let row = (0..self.tc.nc).map(|c| {
                if col_x[i] == Some(c) {
                    quote!(1.0)
                } else {
                    quote!(0.0)
                }
            });
            quote!([#(#row),*])
        });
        quote!([#(#rows),*])
    }

    /// The end of a substep (`x += h/6 Σ w k`) and of the kernel (`a`, `b` from `S`, inert
    /// columns `e_j`, entries that cannot be non-zero `0.0`).
    fn finish(&self) -> (TokenStream, TokenStream) {
        let (tc, l) = (&self.tc, &self.l);
        let (lx, lwt, lax, ls, la, lb) = (&l.x, &l.wt, &l.ax, &l.s, &l.a, &l.b);
        let mut fin = TokenStream::new();
        let mut out = TokenStream::new();
        for i in 0..self.nx {
            let si = self.st(i);
            fin.extend(quote!(#lx[#si] += #lwt * #lax[#si];));
            let arow = (0..self.nx).map(|j| match tc.col_x[j] {
                Some(c) if tc.s[i][c] => {
                    let c = idx(c);
                    quote!(#ls[#si][#c])
                }
                None if i == j => quote!(1.0),
                _ => quote!(0.0),
            });
            let brow = (0..self.nu).map(|l| {
                if tc.s[i][tc.col_u[l]] {
                    let c = idx(tc.col_u[l]);
                    quote!(#ls[#si][#c])
                } else {
                    quote!(0.0)
                }
            });
            out.extend(quote! {
                #la[#si] = [#(#arow),*];
                #lb[#si] = [#(#brow),*];
            });
        }
        (fin, out)
    }

    /// The kernel's doc text, with its sparsity counts.
    fn doc(&self) -> TokenStream {
        let (tc, nx, nu, nc) = (&self.tc, self.nx, self.nu, self.tc.nc);
        let nnz: usize = self.fx.iter().map(Vec::len).sum();
        let nnzu: usize = self.fu.iter().map(Vec::len).sum();
        let s_entries: usize = tc.s.iter().flatten().filter(|&&b| b).count();
        let d_entries: usize = tc.d.iter().flatten().filter(|&&b| b).count();
        let products: usize = (0..nx)
            .map(|i| {
                (0..nc)
                    .filter(|&c| tc.d[i][c])
                    .map(|c| self.fx[i].iter().filter(|(m, _)| tc.s[*m][c]).count())
                    .sum::<usize>()
            })
            .sum();
        doc(&format!(
            "`n` RK4 substeps of length `h` with their forward sensitivities, fused: per \
             stage the tape of [`Model::dynamics_jacobian`](tsov_runtime::model::Model::dynamics_jacobian), \
             then the {nc} sensitivity columns (the non-inert states and the inputs; inert \
             columns stay `e_j`) one at a time through the four stages, summing only the {nnz} structural \
             non-zeros of `∂f/∂x` (of {}) and adding the {nnzu} of `∂f/∂u` (of {}). Each row \
             is computed only in the columns where it can be non-zero (found at codegen time \
             from `S = [I | 0]` through the stage rule to a fixed point over stages and \
             substeps): {s_entries} of the {} entries of `S` and the stage tangents, {d_entries} \
             of the stage derivatives, {products} products per stage instead of {}; the other \
             entries are zero and written as `0.0` to `a` and `b`. Equal to \
             `rk4_sensitivities_generic` up to the sign of a zero.",
            nx * nx,
            nx * nu,
            nx * nc,
            nnz * nc,
        ))
    }
}

impl Emitter<'_> {
    /// `rk4_sensitivities`: one fused kernel for `n` RK4 substeps with their forward
    /// sensitivities, over a compact sensitivity matrix whose columns are the non-inert states
    /// and the inputs. Per substep the four nominal stages come first: each evaluates the
    /// Jacobian tape inside a block (so its locals cannot clash with the kernel's own), keeps
    /// the tape's values (`j0`..`j3`) and computes the next stage point. The sensitivities do
    /// not feed back into the nominal trajectory and the columns are independent, so then each
    /// column is propagated through the four stages on its own, unrolled per entry: the
    /// tangent sums only the structural non-zeros of `∂f/∂x`, adds those of `∂f/∂u`, and feeds
    /// the RK4 accumulation and the next stage's tangent. A column is a few values, where the
    /// whole of `S`, the weighted sums and the tangents would spill around every stage. The
    /// first stage of the first substep has the tangent `[I | 0]`, so its derivative is the
    /// Jacobian itself (no products). The operations per entry are those of
    /// `rk4_sensitivities_generic`, in the same order, so the two agree to the sign of a zero.
    pub(super) fn rk4_sensitivities_fn(&self) -> TokenStream {
        let k = Rk4::new(self);
        let l = &k.l;
        let (lx, lh, ln, la, lb, ls) = (&l.x, &l.h, &l.n, &l.a, &l.b, &l.s);
        let (lxs, lid, lsub, lc, lax, lwt) = (&l.xs, &l.id, &l.sub, &l.c, &l.ax, &l.wt);
        let (ua, pa) = (self.arg_used("u", k.reads_u), self.arg_used("p", k.reads_p));
        let uses_id = k.uses_id();
        let stages = k.stages();
        let (columns, tangents) = k.columns(uses_id);
        let (fin, out) = k.finish();
        let d = k.doc();
        let mut decl = TokenStream::new();
        if k.reads_x {
            decl.extend(quote!(let mut #lxs = *#lx;));
        }
        if uses_id {
            decl.extend(quote!(let #lid = #lsub == 0;));
        }
        if k.reads_x || tangents {
            decl.extend(quote!(let #lc = 0.5 * #lh;));
        }
        let any_d = k.tc.d.iter().flatten().any(|&b| b);
        let s_mut = if any_d {
            quote!(mut)
        } else {
            TokenStream::new()
        };
        // The substep index is read only by the first stage's identity test.
        let lsub_bind = if uses_id {
            lsub.clone()
        } else {
            format_ident!("_{lsub}")
        };
        let ncl = usize_tokens(k.tc.nc);
        let ident_rows = k.identity_rows();
        quote! {
            #d
            fn rk4_sensitivities(
                &self,
                #lx: &mut [f64; NX],
                #ua: &[f64; NU],
                #pa: &[f64; NP],
                #lh: f64,
                #ln: usize,
                #la: &mut [[f64; NX]; NX],
                #lb: &mut [[f64; NU]; NX],
            ) {
                let #s_mut #ls: [[f64; #ncl]; NX] = #ident_rows;
                for #lsub_bind in 0..#ln {
                    let mut #lax = [0.0; NX];
                    #decl
                    #stages
                    let #lwt = #lh / 6.0;
                    #columns
                    #fin
                }
                #out
            }
        }
    }
}
