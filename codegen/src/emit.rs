//! Emission: kernels of the [`ExprGraph`] to Rust tokens (`quote`).
//!
//! A kernel becomes straight-line code: the state, input and parameter arrays destructured
//! into the spec's names, one `let` per node that is used more than once (or that a spec
//! `let`/`output` names, which keeps its spec name), every single-use node inlined into its
//! parent, and one assignment per root (Jacobian entries one per line, structural zeros
//! never written).

use std::collections::{BTreeMap, BTreeSet};

use proc_macro2::{Ident, TokenStream};
use quote::{ToTokens, format_ident, quote};
use tsov_model_spec::spec::{CmpOp, Expr, Func, Guard, IntegratorKind, ModelSpec, Weight};

use crate::graph::{Id, Node, Var};
use crate::literal::{doc, f64_is_negated, f64_tokens, ident, usize_tokens};
use crate::lower::{Kernel, Lowered, Target, const_expr_is_const_evaluable};
use crate::text::{expr_text, guard_text};
use crate::{CodegenError, Options};

/// Item names the generated module defines itself; no spec name may take them.
const RESERVED: [&str; 16] = [
    "NC",
    "NX",
    "NU",
    "NP",
    "NY",
    "NH",
    "N",
    "TC",
    "NW",
    "NZ",
    "NG",
    "DT",
    "SPEC_PATH",
    "SPEC_SHA256",
    "Model",
    "Controller",
];

fn upper(name: &str) -> String {
    name.to_uppercase()
}

/// Which arrays a kernel body reads.
#[derive(Clone, Copy, Debug, Default)]
struct Reads {
    x: bool,
    u: bool,
    p: bool,
}

/// A kernel body: destructuring, shared `let`s, and the token of every root.
struct Body {
    stmts: TokenStream,
    roots: Vec<TokenStream>,
    reads: Reads,
}

/// Emits one lowered spec.
pub struct Emitter<'a> {
    spec: &'a ModelSpec,
    low: &'a Lowered,
    consts: Vec<Ident>,
    arg: BTreeMap<&'static str, Ident>,
    temp_prefix: &'static str,
    options: Options,
}

/// A Markdown list item: `- ` then `text`, continuation lines indented.
fn bullet(text: &str) -> String {
    let mut out = String::from("- ");
    out.push_str(&text.trim_end().replace('\n', "\n  "));
    out.push('\n');
    out
}

fn paren(ts: TokenStream, prec: u8, min: u8) -> TokenStream {
    if prec < min { quote!((#ts)) } else { ts }
}

impl<'a> Emitter<'a> {
    /// Checks names and picks argument names that no spec name shadows.
    pub fn new(
        spec: &'a ModelSpec,
        low: &'a Lowered,
        options: Options,
    ) -> Result<Self, CodegenError> {
        let locals: BTreeSet<String> = spec
            .states
            .iter()
            .map(|s| s.name.clone())
            .chain(spec.inputs.iter().map(|s| s.name.clone()))
            .chain(spec.params.iter().map(|s| s.name.clone()))
            .chain(spec.lets.iter().map(|s| s.name.clone()))
            .chain(spec.outputs.iter().map(|s| s.name.clone()))
            .collect();
        let mut globals: BTreeMap<String, String> = RESERVED
            .iter()
            .map(|r| (r.to_string(), format!("the generated item `{r}`")))
            .collect();
        for c in &spec.consts {
            let u = upper(&c.name);
            if let Some(other) = globals.get(&u) {
                return Err(CodegenError::NameClash(format!(
                    "constant `{}` becomes `{u}`, which is already {other}",
                    c.name
                )));
            }
            globals.insert(u, format!("the constant `{}`", c.name));
        }
        for l in &locals {
            if let Some(other) = globals.get(l) {
                return Err(CodegenError::NameClash(format!(
                    "`{l}` would be shadowed by {other} in the generated code (a local binding \
                     named like a constant is a constant pattern in Rust)"
                )));
            }
        }
        for (what, names) in [
            (
                "state",
                spec.states.iter().map(|s| &s.name).collect::<Vec<_>>(),
            ),
            ("input", spec.inputs.iter().map(|s| &s.name).collect()),
            ("param", spec.params.iter().map(|s| &s.name).collect()),
            ("output", spec.outputs.iter().map(|s| &s.name).collect()),
            (
                "constraint",
                spec.constraints.iter().map(|s| &s.name).collect(),
            ),
            ("mode", spec.modes.iter().map(|s| &s.name).collect()),
            (
                "controller",
                spec.controllers.iter().map(|s| &s.name).collect(),
            ),
        ] {
            let mut seen = BTreeSet::new();
            for n in names {
                if !seen.insert(upper(n)) {
                    return Err(CodegenError::NameClash(format!(
                        "two {what} names become `{what}::{}` in the generated code",
                        upper(n)
                    )));
                }
            }
        }
        let pick = |cands: &[&str]| -> Ident {
            let mut name = cands
                .iter()
                .find(|c| !locals.contains(**c))
                .map_or(cands[0].to_string(), |c| c.to_string());
            while locals.contains(&name) {
                name.push('_');
            }
            ident(&name)
        };
        let mut arg = BTreeMap::new();
        arg.insert("x", pick(&["x", "state", "x_arg"]));
        arg.insert("u", pick(&["u", "input", "u_arg"]));
        arg.insert("p", pick(&["p", "param", "p_arg"]));
        for a in [
            "xdot",
            "jx",
            "ju",
            "y",
            "jy",
            "h",
            "jh",
            "ydot",
            "q",
            "r",
            "q_terminal",
            "mode",
            "controller",
            "ta",
            "tb",
            "da",
            "db",
            "mu",
            "hxx",
            "hxu",
            "huu",
            "axx",
            "axu",
            "auu",
            "xbar",
        ] {
            arg.insert(a, pick(&[a, &format!("{a}_out")]));
        }
        let temp_prefix = if locals
            .iter()
            .any(|n| n.starts_with('t') && n[1..].chars().all(|c| c.is_ascii_digit()))
        {
            "tmp"
        } else {
            "t"
        };
        Ok(Emitter {
            spec,
            low,
            consts: spec.consts.iter().map(|c| ident(&upper(&c.name))).collect(),
            arg,
            temp_prefix,
            options,
        })
    }

    fn a(&self, name: &str) -> &Ident {
        &self.arg[name]
    }

    /// The argument ident, `_`-prefixed when the body does not read it.
    fn arg_used(&self, name: &str, used: bool) -> Ident {
        if used {
            self.a(name).clone()
        } else {
            format_ident!("_{}", self.a(name))
        }
    }

    fn var(&self, v: Var) -> TokenStream {
        match v {
            Var::Const(i) => {
                let c = &self.consts[i];
                quote!(#c)
            }
            Var::Param(i) => ident(&self.spec.params[i].name).into_token_stream(),
            Var::State(i) => ident(&self.spec.states[i].name).into_token_stream(),
            Var::Input(i) => ident(&self.spec.inputs[i].name).into_token_stream(),
        }
    }

    fn reference(&self, id: Id, bound: &[Option<Ident>]) -> (TokenStream, u8) {
        match &bound[id.index()] {
            Some(name) => (quote!(#name), 4),
            None => self.render(id, bound),
        }
    }

    /// Tokens of node `id` and their precedence (0 `if`, 1 additive, 2 multiplicative,
    /// 3 unary, 4 atom).
    fn render(&self, id: Id, bound: &[Option<Ident>]) -> (TokenStream, u8) {
        let r = |c: Id, min: u8| {
            let (t, p) = self.reference(c, bound);
            paren(t, p, min)
        };
        match self.low.graph.node(id) {
            Node::Num(b) => {
                let v = f64::from_bits(b);
                (f64_tokens(v), if f64_is_negated(v) { 3 } else { 4 })
            }
            Node::Var(v) => (self.var(v), 4),
            Node::Neg(a) => {
                let a = r(a, 4);
                (quote!(-#a), 3)
            }
            Node::Add(a, b) => {
                let (a, b) = (r(a, 1), r(b, 2));
                (quote!(#a + #b), 1)
            }
            Node::Sub(a, b) => {
                let (a, b) = (r(a, 1), r(b, 2));
                (quote!(#a - #b), 1)
            }
            Node::Mul(a, b) => {
                let (a, b) = (r(a, 2), r(b, 3));
                (quote!(#a * #b), 2)
            }
            Node::Div(a, b) => {
                let (a, b) = (r(a, 2), r(b, 3));
                (quote!(#a / #b), 2)
            }
            Node::SafeDiv(a, b) => {
                let (a, b) = (r(a, 2), r(b, 4));
                (quote!(if #b == 0.0 { 0.0 } else { #a / #b }), 0)
            }
            Node::Powi(a, n) => {
                let a = r(a, 4);
                let m = n.unsigned_abs();
                if (1..=4).contains(&m) {
                    let mut prod = a.clone();
                    for _ in 1..m {
                        prod = quote!(#prod * #a);
                    }
                    let pp = if m == 1 { 4 } else { 2 };
                    if n > 0 {
                        (prod, pp)
                    } else {
                        let prod = paren(prod, pp, 3);
                        (quote!(1.0 / #prod), 2)
                    }
                } else {
                    let e = f64_tokens(f64::from(n));
                    (quote!(libm::pow(#a, #e)), 4)
                }
            }
            Node::Call1(f, a) => {
                let a0 = r(a, 0);
                match f {
                    Func::Wrap => (quote!(libm::atan2(libm::sin(#a0), libm::cos(#a0))), 4),
                    Func::Sign => {
                        let a = r(a, 1);
                        (
                            quote!(if #a > 0.0 { 1.0 } else if #a < 0.0 { -1.0 } else { 0.0 }),
                            0,
                        )
                    }
                    _ => {
                        let name = libm_name(f);
                        (quote!(libm::#name(#a0)), 4)
                    }
                }
            }
            Node::Call2(f, a, b) => {
                let (a, b) = (r(a, 0), r(b, 0));
                let name = libm_name(f);
                (quote!(libm::#name(#a, #b)), 4)
            }
            Node::Select { a, b, t, e } => {
                let (a, b, t, e) = (r(a, 1), r(b, 1), r(t, 0), r(e, 0));
                (quote!(if #a <= #b { #t } else { #e }), 0)
            }
        }
    }

    /// Straight-line code for `kernel`, reading inputs only when `inputs` is true.
    fn body(&self, kernel: &Kernel) -> Body {
        let g = &self.low.graph;
        let ids = kernel.ids();
        let reach = g.reachable(&ids);
        let n = g.len();
        let mut uses = vec![0u32; n];
        let mut forced = vec![false; n];
        let mut vars = BTreeSet::new();
        for (i, node) in g.nodes().iter().enumerate() {
            if !reach[i] {
                continue;
            }
            if let Node::Var(v) = node {
                vars.insert(*v);
            }
            for c in node.children() {
                uses[c.index()] += 1;
            }
            match *node {
                Node::Powi(a, m) if m.unsigned_abs() >= 2 => forced[a.index()] = true,
                Node::Call1(Func::Wrap | Func::Sign, a) | Node::SafeDiv(_, a) => {
                    forced[a.index()] = true
                }
                _ => {}
            }
        }
        for id in &ids {
            uses[id.index()] += 1;
        }
        // `sin(a)` and `cos(a)` of the same argument share one argument reduction:
        // `let (s, c) = tsov_runtime::math::sincos(a);` (bit-identical to the two libm calls:
        // libm's sincos algorithm, inlined, so the kernel pays no out-of-line calls).
        let mut trig: BTreeMap<usize, (Option<usize>, Option<usize>)> = BTreeMap::new();
        for (i, node) in g.nodes().iter().enumerate() {
            match *node {
                Node::Call1(Func::Sin, a) if reach[i] => {
                    trig.entry(a.index()).or_default().0 = Some(i)
                }
                Node::Call1(Func::Cos, a) if reach[i] => {
                    trig.entry(a.index()).or_default().1 = Some(i)
                }
                _ => {}
            }
        }
        let mut partner: Vec<Option<(usize, usize)>> = vec![None; n];
        for &(sin, cos) in trig.values() {
            if let (Some(si), Some(ci)) = (sin, cos) {
                forced[si] = true;
                forced[ci] = true;
                partner[si] = Some((si, ci));
                partner[ci] = Some((si, ci));
            }
        }
        let mut stmts = TokenStream::new();
        let reads = Reads {
            x: vars.iter().any(|v| matches!(v, Var::State(_))),
            u: vars.iter().any(|v| matches!(v, Var::Input(_))),
            p: vars.iter().any(|v| matches!(v, Var::Param(_))),
        };
        let destructure = |names: Vec<&String>, var: fn(usize) -> Var, arg: &Ident| {
            let pats = names.iter().enumerate().map(|(i, name)| {
                if vars.contains(&var(i)) {
                    ident(name).into_token_stream()
                } else {
                    quote!(_)
                }
            });
            quote!(let [#(#pats),*] = *#arg;)
        };
        if reads.u {
            stmts.extend(destructure(
                self.spec.inputs.iter().map(|s| &s.name).collect(),
                Var::Input,
                self.a("u"),
            ));
        }
        if reads.x {
            stmts.extend(destructure(
                self.spec.states.iter().map(|s| &s.name).collect(),
                Var::State,
                self.a("x"),
            ));
        }
        if reads.p {
            stmts.extend(destructure(
                self.spec.params.iter().map(|s| &s.name).collect(),
                Var::Param,
                self.a("p"),
            ));
        }
        let mut bound: Vec<Option<Ident>> = vec![None; n];
        let mut k = 0usize;
        for i in 0..n {
            if !reach[i] || g.nodes()[i].is_leaf() {
                continue;
            }
            if bound[i].is_some() {
                continue;
            }
            let id = Id::from_index(i);
            let named = self.low.names.get(&id);
            if let Some((si, ci)) = partner[i] {
                let mut name_of = |j: usize| match self.low.names.get(&Id::from_index(j)) {
                    Some(s) => ident(s),
                    None => {
                        k += 1;
                        format_ident!("{}{}", self.temp_prefix, k - 1)
                    }
                };
                let (sn, cn) = (name_of(si), name_of(ci));
                let arg = match g.node(id) {
                    Node::Call1(_, a) => self.reference(a, &bound).0,
                    _ => unreachable!("partner nodes are sin/cos calls"),
                };
                stmts.extend(quote!(let (#sn, #cn) = tsov_runtime::math::sincos(#arg);));
                bound[si] = Some(sn);
                bound[ci] = Some(cn);
                continue;
            }
            if uses[i] > 1 || named.is_some() || forced[i] {
                let (e, _) = self.render(id, &bound);
                let name = match named {
                    Some(s) => ident(s),
                    None => {
                        k += 1;
                        format_ident!("{}{}", self.temp_prefix, k - 1)
                    }
                };
                stmts.extend(quote!(let #name = #e;));
                bound[i] = Some(name);
            }
        }
        let roots = ids.iter().map(|&id| self.reference(id, &bound).0).collect();
        Body {
            stmts,
            roots,
            reads,
        }
    }

    fn index(&self, module: &str, name: &str) -> TokenStream {
        let m = ident(module);
        let c = ident(&upper(name));
        quote!(#m::#c)
    }

    fn target(&self, t: Target) -> TokenStream {
        let s = self.spec;
        let st = |i: usize| self.index("state", &s.states[i].name);
        let inp = |i: usize| self.index("input", &s.inputs[i].name);
        let out = |i: usize| self.index("output", &s.outputs[i].name);
        let con = |i: usize| self.index("constraint", &s.constraints[i].name);
        match t {
            Target::Xdot(i) => {
                let (a, i) = (self.a("xdot"), st(i));
                quote!(#a[#i])
            }
            Target::Jx(i, j) => {
                let (a, i, j) = (self.a("jx"), st(i), st(j));
                quote!(#a[#i][#j])
            }
            Target::Ju(i, j) => {
                let (a, i, j) = (self.a("ju"), st(i), inp(j));
                quote!(#a[#i][#j])
            }
            Target::Y(i) => {
                let (a, i) = (self.a("y"), out(i));
                quote!(#a[#i])
            }
            Target::Jy(i, j) => {
                let (a, i, j) = (self.a("jy"), out(i), st(j));
                quote!(#a[#i][#j])
            }
            Target::H(i) => {
                let (a, i) = (self.a("h"), con(i));
                quote!(#a[#i])
            }
            Target::Jh(i, j) => {
                let (a, i, j) = (self.a("jh"), con(i), st(j));
                quote!(#a[#i][#j])
            }
            Target::Ydot(i) => {
                let (a, i) = (self.a("ydot"), out(i));
                quote!(#a[#i])
            }
            Target::GuardOperand(_) => unreachable!("guard operands are not assigned"),
            Target::Fzz(..) | Target::Yxx(..) | Target::Hxx(..) => {
                unreachable!("second derivatives are contracted, not assigned")
            }
        }
    }

    /// The argument ident for the output array `name` of `kernel`, `_`-prefixed when the
    /// kernel writes nothing into it (no rows, or a Jacobian without structural non-zeros).
    fn out_arg(&self, kernel: &Kernel, name: &str, is: fn(&Target) -> bool) -> Ident {
        self.arg_used(name, kernel.roots.iter().any(|(t, _)| is(t)))
    }

    /// The body of a kernel that assigns its roots.
    fn assigning_body(&self, kernel: &Kernel) -> (TokenStream, Reads) {
        let body = self.body(kernel);
        let mut ts = body.stmts;
        for ((t, _), e) in kernel.roots.iter().zip(body.roots) {
            let t = self.target(*t);
            ts.extend(quote!(#t = #e;));
        }
        (ts, body.reads)
    }

    /// The inert states: those no derivative depends on, i.e. whose column of `∂f/∂x` is
    /// structurally zero (`Model::INERT_STATES`; the tangent, fused and Hessian kernels skip
    /// their columns).
    fn inert_states(&self) -> Vec<bool> {
        inert_states(self.low, self.spec.states.len())
    }

    /// Whether some spec name (state, input, parameter, `let` or output) starts with `pre`: the
    /// emitters pick their local-variable prefixes so that they never shadow a spec name.
    fn name_taken(&self, pre: &str) -> bool {
        let s = self.spec;
        s.states
            .iter()
            .map(|v| &v.name)
            .chain(s.inputs.iter().map(|v| &v.name))
            .chain(s.params.iter().map(|v| &v.name))
            .chain(s.lets.iter().map(|v| &v.name))
            .chain(s.outputs.iter().map(|v| &v.name))
            .any(|n| n.starts_with(pre))
    }

    /// `dynamics_tangent`: the Jacobian kernel's tape with the Jacobian entries bound to
    /// locals, then the products `da = f_x ta`, `db = f_x tb + f_u` over the structural
    /// non-zeros only, one `from_fn` per state row (the compiler vectorises the columns).
    fn dynamics_tangent_fn(&self) -> TokenStream {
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
    fn tangent_products(&self, exprs: Vec<TokenStream>) -> (TokenStream, bool, bool, usize) {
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

    /// A second-derivative kernel contracted with a runtime multiplier `mu`:
    /// `Σ_i mu_i ∂²(row i)/∂z_a∂z_b` for every `(a, b)` with a structural non-zero, written
    /// to both triangles. `kernel`'s roots are the upper-triangle entries (`Fzz`, `Yxx` or
    /// `Hxx`); `nx` is the number of state coordinates (the rest, for `Fzz`, are inputs).
    /// Returns the statements and whether the body reads `x`, `u`, `p`, `mu`, and writes
    /// `hxx`, `hxu`, `huu`.
    fn hessian_body(&self, kernel: &Kernel, mult: &str) -> (TokenStream, Reads, [bool; 4]) {
        let body = self.body(kernel);
        let mut ts = body.stmts;
        let (entries, writes) = self.hessian_entries(kernel, body.roots, mult);
        ts.extend(entries);
        (ts, body.reads, writes)
    }

    /// The second half of [`Emitter::hessian_body`]: the kernel's roots (their expressions
    /// `exprs`, from a tape emitted before) bound to locals and contracted with the
    /// multipliers into the entries.
    fn hessian_entries(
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
    fn hessian_fns(&self) -> TokenStream {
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

    /// `dynamics_hessian_congruence`: the exact Hessian's stage kernel `acc += Tᵀ H T`, with
    /// the entries of `H = ∇²(muᵀ f)` as locals (from [`Emitter::hessian_body`], the same
    /// tape as `dynamics_hessian`) and the congruence unrolled over their structural
    /// non-zeros: `(H T)_a = Σ_b H_ab T_b` only for the state rows `a` with curvature
    /// (rows of literal width, so the compiler vectorises them), then `T_aᵀ (H T)_a` into
    /// the rows of the non-inert states (an inert state's row of `T` is zero in every row
    /// with curvature). The runtime's default does the same with a zero test per entry.
    fn congruence_fn(&self) -> TokenStream {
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

    /// `dynamics_vjp`: the Jacobian kernel's tape (without the input columns) with the
    /// entries of `∂f/∂x` bound to locals, then `xbar = (∂f/∂x)ᵀ mu` column by column over
    /// the structural non-zeros only, each sum in increasing row order (the exact Hessian's
    /// reverse sweep through one RK4 stage; the trait's default multiplies the dense
    /// Jacobian in the same order).
    fn dynamics_vjp_fn(&self) -> TokenStream {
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

    /// `dynamics_tangent_congruence`: [`Emitter::congruence_fn`] and
    /// [`Emitter::dynamics_tangent_fn`] at one stage point over one tape, the union of the
    /// Hessian's and the Jacobian's (their common subexpressions, e.g. a `sincos` of the
    /// heading, evaluated once). Every root is the same expression as in the two kernels, so
    /// the results are theirs bit for bit.
    fn tangent_congruence_fn(&self) -> TokenStream {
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
        let s = self.spec;
        let (nx, nu) = (s.states.len(), s.inputs.len());
        let dh = &self.low.dynamics_hessian;
        // Structural non-zeros of H in z = (x, u), upper triangle.
        let mut nz: BTreeSet<(usize, usize)> = BTreeSet::new();
        for (t, _) in &dh.roots {
            if let Target::Fzz(_, a, b) = *t {
                nz.insert((a.min(b), a.max(b)));
            }
        }
        let has = |a: usize, b: usize| nz.contains(&(a.min(b), a.max(b)));
        let inert = self.inert_states();
        let st = |i: usize| self.index("state", &s.states[i].name);
        let inp = |i: usize| self.index("input", &s.inputs[i].name);
        let (hxx, hxu, huu) = (self.a("hxx"), self.a("hxu"), self.a("huu"));
        let (ta, tb) = (self.a("ta"), self.a("tb"));
        let (axx, axu, auu) = (self.a("axx"), self.a("axu"), self.a("auu"));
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
        let entry = |a: usize, b: usize| -> TokenStream {
            if b < nx {
                let (sa, sb) = (st(a), st(b));
                quote!(#hxx[#sa][#sb])
            } else {
                let (sa, ib) = (st(a), inp(b - nx));
                quote!(#hxu[#sa][#ib])
            }
        };
        // (H T)_a for the state rows with curvature: `vx_a` over the state directions,
        // `vu_a` over the input directions.
        let pre = if self.name_taken("ht") {
            "stage_ht"
        } else {
            "ht"
        };
        let vx_name = |a: usize| format_ident!("{pre}x_{a}");
        let vu_name = |a: usize| format_ident!("{pre}u_{a}");
        // With inert states, `(H T)_a` and the `axx` rows run over the other states' columns
        // only (`cols`): an inert column of `ta` is zero in every row with curvature, so the
        // skipped terms are exact zeros and the inert columns of `axx` stay zero.
        let cols_name = format_ident!("{pre}_cols");
        let cols: Vec<TokenStream> = (0..nx).filter(|&j| !inert[j]).map(st).collect();
        let compact = cols.len() < nx;
        // The products, after the column table if they read it (a spec whose states are all
        // inert has no curvature rows and no table).
        let mut prod = TokenStream::new();
        let mut cols_used = false;
        let ncols = usize_tokens(cols.len());
        let mut live: Vec<usize> = Vec::new();
        let mut reads_t = false;
        for a in 0..nx {
            let bx: Vec<usize> = (0..nx).filter(|&b| has(a, b)).collect();
            let bu: Vec<usize> = (0..nu).filter(|&l| has(a, nx + l)).collect();
            if bx.is_empty() && bu.is_empty() {
                continue;
            }
            live.push(a);
            let (vx, vu) = (vx_name(a), vu_name(a));
            let tx = bx.iter().map(|&b| {
                let (e, sb) = (entry(a, b), st(b));
                quote!(#e * #ta[#sb][j])
            });
            let tu = bx.iter().map(|&b| {
                let (e, sb) = (entry(a, b), st(b));
                quote!(#e * #tb[#sb][j])
            });
            let m = if bu.is_empty() { quote!() } else { quote!(mut) };
            if bx.is_empty() {
                let w = if compact { quote!(#ncols) } else { quote!(NX) };
                prod.extend(quote!(let #vx = [0.0; #w]; let #m #vu = [0.0; NU];));
            } else {
                reads_t = true;
                let vx_def = if compact {
                    cols_used = true;
                    quote! {
                        let #vx: [f64; #ncols] = core::array::from_fn(|c| {
                            let j = #cols_name[c];
                            #(#tx)+*
                        });
                    }
                } else {
                    quote!(let #vx: [f64; NX] = core::array::from_fn(|j| #(#tx)+*);)
                };
                prod.extend(quote! {
                    #vx_def
                    let #m #vu: [f64; NU] = core::array::from_fn(|j| #(#tu)+*);
                });
            }
            for &l in &bu {
                let (e, il) = (entry(a, nx + l), inp(l));
                prod.extend(quote!(#vu[#il] += #e;));
            }
        }
        // T_aᵀ (H T)_a into the non-inert state rows and the input rows, over the rows `a`
        // whose tangent entry can be non-zero: the stage tangents of the RK4 recursion from
        // `[I | 0]` have the structural zeros of the fused kernel's sensitivities
        // (`tangent_columns`), and a skipped term is an exact zero.
        let tc = tangent_columns_of(self.low, nx, nu);
        let t_x = |a: usize, r: usize| tc.col_x[r].is_none_or(|c| tc.s[a][c]);
        let t_u = |a: usize, l: usize| tc.s[a][tc.col_u[l]];
        let input_rows = (0..nu).any(|l| (0..nx + nu).any(|b| has(nx + l, b)));
        if !live.is_empty() {
            reads_t = true;
            for r in (0..nx).filter(|&r| !inert[r]) {
                let sr = st(r);
                let idx = if compact { quote!(c) } else { quote!(j) };
                let rows: Vec<usize> = live.iter().copied().filter(|&a| t_x(a, r)).collect();
                if rows.is_empty() {
                    continue;
                }
                let px = rows.iter().map(|&a| {
                    let (sa, vx) = (st(a), vx_name(a));
                    quote!(#ta[#sa][#sr] * #vx[#idx])
                });
                let pu = rows.iter().map(|&a| {
                    let (sa, vu) = (st(a), vu_name(a));
                    quote!(#ta[#sa][#sr] * #vu[j])
                });
                if compact {
                    cols_used = true;
                    // `a = a + t` with one term is `a += t` (clippy's `assign_op_pattern`).
                    let update = if rows.len() == 1 {
                        quote!(#axx[#sr][j] += #(#px)+*;)
                    } else {
                        quote!(#axx[#sr][j] = #axx[#sr][j] + #(#px)+*;)
                    };
                    prod.extend(quote! {
                        for (c, &j) in #cols_name.iter().enumerate() {
                            #update
                        }
                    });
                } else {
                    prod.extend(quote! {
                        #axx[#sr] = core::array::from_fn(|j| #axx[#sr][j] + #(#px)+*);
                    });
                }
                prod.extend(quote! {
                    #axu[#sr] = core::array::from_fn(|j| #axu[#sr][j] + #(#pu)+*);
                });
            }
        }
        for r in 0..nu {
            let ir = inp(r);
            let mut terms: Vec<TokenStream> = live
                .iter()
                .filter(|&&a| t_u(a, r))
                .map(|&a| {
                    let (sa, vu) = (st(a), vu_name(a));
                    quote!(#tb[#sa][#ir] * #vu[j])
                })
                .collect();
            // The input row r of H T (its input columns): Σ_b hxu[b][r] tb[b] + huu[r].
            if input_rows {
                for b in (0..nx).filter(|&b| has(b, nx + r)) {
                    let sb = st(b);
                    reads_t = true;
                    terms.push(quote!(#hxu[#sb][#ir] * #tb[#sb][j]));
                }
                for l in (0..nu).filter(|&l| has(nx + r, nx + l)) {
                    let il = inp(l);
                    terms.push(quote!(if j == #il { #huu[#ir][#il] } else { 0.0 }));
                }
            }
            if !terms.is_empty() {
                prod.extend(quote! {
                    #auu[#ir] = core::array::from_fn(|j| #auu[#ir][j] + #(#terms)+*);
                });
            }
        }
        let writes = !live.is_empty() || input_rows;
        if cols_used {
            ts.extend(quote!(let #cols_name = [#(#cols),*];));
        }
        ts.extend(prod);
        (ts, live, reads_t, writes)
    }

    /// `rk4_sensitivities`: one fused kernel for `n` RK4 substeps with their forward
    /// sensitivities, over a compact sensitivity matrix whose columns are the non-inert states
    /// and the inputs. Per substep the four nominal stages come first: each evaluates the
    /// Jacobian tape inside a block (so its locals cannot clash with the kernel's own), keeps
    /// the tape's values (`j0`..`j3`) and computes the next stage point. The sensitivities do
    /// not feed back into the nominal trajectory and the columns are independent, so then each
    /// column is propagated through the four stages on its own, unrolled per entry: the
    /// tangent sums only the structural non-zeros of `∂f/∂x`, adds those of `∂f/∂u`, and feeds
    /// the RK4 accumulation and the next stage's tangent. Row by row, all of `S`, the weighted
    /// sums and the tangents were live at once and spilled around every stage; a column is a
    /// few values (callgrind: the paper fish's RTI step 2.7 % cheaper, bit-identical). The
    /// first stage of the first substep has the tangent `[I | 0]`, so its derivative is the
    /// Jacobian itself (no products). The operations per entry are those of
    /// `rk4_sensitivities_generic`, in the same order, so the two agree to the sign of a zero.
    fn rk4_sensitivities_fn(&self) -> TokenStream {
        let s = self.spec;
        let dj = &self.low.dynamics_jacobian;
        let body = self.body(dj);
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
        let taken = |pre: &str| self.name_taken(pre);
        let pre = ["rk_", "rk4_", "fused_rk_"]
            .into_iter()
            .find(|p| !taken(p))
            .unwrap_or("fused_rk4_kernel_");
        let l = |name: &str| format_ident!("{pre}{name}");
        let (lx, lh, ln, la, lb) = (l("x"), l("h"), l("n"), l("a"), l("b"));
        let (ls, lt, lxs, lk, lj, ld) = (l("s"), l("t"), l("xs"), l("k"), l("j"), l("d"));
        let (lax, las, lwt, lc, lid, lsub) = (l("ax"), l("as"), l("wt"), l("c"), l("id"), l("sub"));
        let tc = tangent_columns_of(self.low, nx, nu);
        let (col_x, col_u, nc) = (&tc.col_x, &tc.col_u, tc.nc);
        let ncl = usize_tokens(nc);
        let nj = usize_tokens(jac.len());
        let lj_bind = if jac.is_empty() {
            format_ident!("_{lj}")
        } else {
            lj.clone()
        };
        let (xa, ua, pa) = (
            self.a("x"),
            self.arg_used("u", body.reads.u),
            self.arg_used("p", body.reads.p),
        );
        let bind_x = if body.reads.x {
            quote!(let #xa: &[f64; NX] = &#lxs;)
        } else {
            TokenStream::new()
        };
        let stmts = body.stmts;
        // Without a state read the stage point is never read.
        let reads_x = body.reads.x;
        let st = |i: usize| self.index("state", &s.states[i].name);
        let idx = |k: usize| usize_tokens(k);
        // S = [I | 0] in compact columns.
        let ident_rows = (0..nx).map(|i| {
            let row = (0..nc).map(|c| {
                if col_x[i] == Some(c) {
                    quote!(1.0)
                } else {
                    quote!(0.0)
                }
            });
            quote!([#(#row),*])
        });
        // One entry of a stage derivative, `d[i][c] = Σ_m f_x[i][m] T[m][c] (+ f_u[i][c])`,
        // summing only the products whose tangent entry can be non-zero, in the order of the
        // generic recursion (which adds the others' zeros). Outside the entries a stage
        // derivative can reach, every stage tangent is `S` itself (`S + c·0`, the same value up
        // to the sign of a zero), so those are read from `S`, the others from the column's
        // tangent of the previous stage.
        let entry = |i: usize, c: usize, j: &Ident, k: usize| -> TokenStream {
            let terms: Vec<TokenStream> = fx[i]
                .iter()
                .filter(|(m, _)| tc.s[*m][c])
                .map(|(m, kk)| {
                    let (sm, cc, kk) = (st(*m), idx(c), idx(*kk));
                    if k > 0 && tc.d[*m][c] {
                        quote!(#j[#kk] * #lt[#sm])
                    } else {
                        quote!(#j[#kk] * #ls[#sm][#cc])
                    }
                })
                .collect();
            let input = fu[i].iter().find(|(l, _)| col_u[*l] == c).map(|(_, kk)| {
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
        };
        // At `T = [I | 0]` (the first stage of the first substep) the entry is the Jacobian's.
        let id_entry = |i: usize, c: usize, j: &Ident| -> TokenStream {
            let e = if c < col_u.first().copied().unwrap_or(nc) {
                fx[i]
                    .iter()
                    .find(|(m, _)| col_x[*m] == Some(c))
                    .map(|(_, k)| *k)
            } else {
                fu[i].iter().find(|(l, _)| col_u[*l] == c).map(|(_, k)| *k)
            };
            match e {
                Some(k) => {
                    let k = idx(k);
                    quote!(#j[#k])
                }
                None => quote!(0.0),
            }
        };
        let ljs: Vec<Ident> = (0..4).map(|k| l(&format!("j{k}"))).collect();
        let rows_d: Vec<Vec<usize>> = (0..nc)
            .map(|c| (0..nx).filter(|&i| tc.d[i][c]).collect())
            .collect();
        // Where the identity changes nothing (no product with a tangent), no branch.
        let id_differs = |c: usize| {
            rows_d[c].iter().any(|&i| {
                id_entry(i, c, &ljs[0]).to_string() != entry(i, c, &ljs[0], 0).to_string()
            })
        };
        let uses_id = (0..nc).any(id_differs);
        // The nominal stages first: each one's point, derivative and Jacobian tape (kept in
        // `j0`..`j3`). The sensitivities do not feed back into them, so the columns below
        // are propagated afterwards, one at a time.
        let mut stages = TokenStream::new();
        for (k, wt) in [1.0, 2.0, 2.0, 1.0].into_iter().enumerate() {
            let mut body = TokenStream::new();
            for i in 0..nx {
                let (si, ii) = (st(i), idx(i));
                if k == 0 {
                    body.extend(quote!(#lax[#si] = #lk[#ii];));
                } else {
                    let wt = f64_tokens(wt);
                    body.extend(quote!(#lax[#si] += #wt * #lk[#ii];));
                }
            }
            if k < 3 && reads_x {
                let c = if k < 2 { quote!(#lc) } else { quote!(#lh) };
                for i in 0..nx {
                    let (si, ii) = (st(i), idx(i));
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
            let jk = &ljs[k];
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
        // Then each sensitivity column through the four stages: its rows of the stage
        // derivative `d`, the weighted sum `as` and the next tangent `t`, a few values at a
        // time (row-wise, the whole of `S`, the sums and the tangents were live at once). The
        // operations per entry are those of the row-wise recursion, in the same order.
        let mut columns = TokenStream::new();
        let mut tangents = false;
        // Columns with the same rows go next to each other: the compiler pairs their
        // identical operations into packed ones (the paper fish's RTI step 0.7 % cheaper than
        // in column order).
        let mut order: Vec<usize> = (0..nc).collect();
        order.sort_by_key(|&c| (rows_d[c].clone(), c));
        for c in order {
            let rows = &rows_d[c];
            if rows.is_empty() {
                continue;
            }
            let cc = idx(c);
            // The next stage reads the tangent only where a row depends on a state whose
            // entry a stage derivative reaches (elsewhere the tangent is `S`).
            let reads_tc = rows.iter().any(|&i| fx[i].iter().any(|(m, _)| tc.d[*m][c]));
            tangents |= reads_tc;
            let mut body = TokenStream::new();
            for (k, jk) in ljs.iter().enumerate() {
                let row_of = |f: &dyn Fn(usize) -> TokenStream| {
                    let entries =
                        (0..nx).map(|i| if rows.contains(&i) { f(i) } else { quote!(0.0) });
                    quote!([#(#entries),*])
                };
                let general = row_of(&|i| entry(i, c, jk, k));
                if k == 0 && uses_id && id_differs(c) {
                    let id = row_of(&|i| id_entry(i, c, jk));
                    body.extend(quote!(let #ld: [f64; NX] = if #lid { #id } else { #general };));
                } else {
                    body.extend(quote!(let #ld: [f64; NX] = #general;));
                }
                // The first stage starts the weighted sums (`0 + 1·d` is `d` up to the sign
                // of a zero), the others add to them.
                if k == 0 {
                    body.extend(quote!(let mut #las = #ld;));
                } else {
                    for &i in rows {
                        let si = st(i);
                        if k == 3 {
                            body.extend(quote!(#las[#si] += #ld[#si];));
                        } else {
                            body.extend(quote!(#las[#si] += 2.0 * #ld[#si];));
                        }
                    }
                }
                if k < 3 && reads_tc {
                    let cst = if k < 2 { quote!(#lc) } else { quote!(#lh) };
                    let entries = (0..nx).map(|i| {
                        if rows.contains(&i) {
                            let si = st(i);
                            quote!(#ls[#si][#cc] + #cst * #ld[#si])
                        } else {
                            quote!(0.0)
                        }
                    });
                    body.extend(quote!(let #lt: [f64; NX] = [#(#entries),*];));
                }
            }
            for &i in rows {
                let si = st(i);
                body.extend(quote!(#ls[#si][#cc] += #lwt * #las[#si];));
            }
            columns.extend(quote!({ #body }));
        }
        let mut fin = TokenStream::new();
        let mut out = TokenStream::new();
        for i in 0..nx {
            let si = st(i);
            fin.extend(quote!(#lx[#si] += #lwt * #lax[#si];));
            let arow = (0..nx).map(|j| match col_x[j] {
                Some(c) if tc.s[i][c] => {
                    let c = idx(c);
                    quote!(#ls[#si][#c])
                }
                None if i == j => quote!(1.0),
                _ => quote!(0.0),
            });
            let brow = (0..nu).map(|l| {
                if tc.s[i][col_u[l]] {
                    let c = idx(col_u[l]);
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
        let nnz: usize = fx.iter().map(Vec::len).sum();
        let nnzu: usize = fu.iter().map(Vec::len).sum();
        let s_entries: usize = tc.s.iter().flatten().filter(|&&b| b).count();
        let d_entries: usize = tc.d.iter().flatten().filter(|&&b| b).count();
        let products: usize = (0..nx)
            .map(|i| {
                (0..nc)
                    .filter(|&c| tc.d[i][c])
                    .map(|c| fx[i].iter().filter(|(m, _)| tc.s[*m][c]).count())
                    .sum::<usize>()
            })
            .sum();
        let d = doc(&format!(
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
        ));
        let any_d = d_entries > 0;
        let mut decl = TokenStream::new();
        if reads_x {
            decl.extend(quote!(let mut #lxs = *#lx;));
        }
        if uses_id {
            decl.extend(quote!(let #lid = #lsub == 0;));
        }
        if reads_x || tangents {
            decl.extend(quote!(let #lc = 0.5 * #lh;));
        }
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
                let #s_mut #ls: [[f64; #ncl]; NX] = [#(#ident_rows),*];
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
    fn model_impl(&self) -> TokenStream {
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
        // Emitted only when the spec has input constraints: the trait's default is "none", and
        // specs without them keep a byte-identical file.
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

        let (x, u, p) = ("x", "u", "p");
        let (dyn_body, r) = self.assigning_body(&self.low.dynamics);
        let (xa, ua, pa) = (
            self.arg_used(x, r.x),
            self.arg_used(u, r.u),
            self.arg_used(p, r.p),
        );
        let xdot = &self.out_arg(&self.low.dynamics, "xdot", |t| matches!(t, Target::Xdot(_)));
        let dynamics_doc = doc(&format!(
            "The dynamics `{} = f(x, u, p)`, one row per state:\n\n{}",
            self.a("xdot"),
            self.state_list_doc()
        ));
        let dynamics = quote! {
            #dynamics_doc
            fn dynamics(&self, #xa: &[f64; NX], #ua: &[f64; NU], #pa: &[f64; NP], #xdot: &mut [f64; NX]) {
                #dyn_body
            }
        };

        let (dj_body, r) = self.assigning_body(&self.low.dynamics_jacobian);
        let dj = &self.low.dynamics_jacobian;
        let (xa, ua, pa) = (
            self.arg_used(x, r.x),
            self.arg_used(u, r.u),
            self.arg_used(p, r.p),
        );
        let xdot = &self.out_arg(dj, "xdot", |t| matches!(t, Target::Xdot(_)));
        let jx = &self.out_arg(dj, "jx", |t| matches!(t, Target::Jx(..)));
        let ju = &self.out_arg(dj, "ju", |t| matches!(t, Target::Ju(..)));
        let nnz_x = self
            .low
            .dynamics_jacobian
            .roots
            .iter()
            .filter(|(t, _)| matches!(t, Target::Jx(..)))
            .count();
        let nnz_u = self
            .low
            .dynamics_jacobian
            .roots
            .iter()
            .filter(|(t, _)| matches!(t, Target::Ju(..)))
            .count();
        let dj_doc = doc(&format!(
            "`f` with its Jacobians `{jx} = ∂f/∂x` ({nnz_x} structural non-zeros of {}) and \
             `{ju} = ∂f/∂u` ({nnz_u} of {}), differentiated symbolically from the rows of \
             [`Model::dynamics`](tsov_runtime::model::Model::dynamics); entries not written are \
             structurally zero.",
            s.states.len() * s.states.len(),
            s.states.len() * s.inputs.len()
        ));
        let dynamics_jacobian = quote! {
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
        };

        let dynamics_tangent = self.dynamics_tangent_fn();
        // Left out, the trait's default (`rk4_sensitivities_generic` over `dynamics_tangent`)
        // computes the same products in a loop: the size option's trade.
        let rk4_sensitivities = if self.options.fused_rk4 {
            self.rk4_sensitivities_fn()
        } else {
            TokenStream::new()
        };

        let xp_kernel = |kernel: &Kernel,
                         method: &str,
                         out: &str,
                         jac: Option<&str>,
                         rows: &str,
                         docs: String| {
            let (b, r) = self.assigning_body(kernel);
            let (xa, pa) = (self.arg_used(x, r.x), self.arg_used(p, r.p));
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
        };
        let outputs_doc = format!(
            "The error outputs `y = g(x, p)` the cost weighs:\n\n{}",
            self.output_list_doc()
        );
        let outputs = xp_kernel(&self.low.outputs, "outputs", "y", None, "NY", outputs_doc);
        let oj_nnz = self
            .low
            .outputs_jacobian
            .roots
            .iter()
            .filter(|(t, _)| matches!(t, Target::Jy(..)))
            .count();
        let outputs_jacobian = xp_kernel(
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
        let constraints_doc = format!(
            "The path-constraint expressions `h(x, p)` (bounds in `CONSTRAINTS`):\n\n{}",
            self.constraint_list_doc()
        );
        let constraints_fn = xp_kernel(
            &self.low.constraints,
            "constraints",
            "h",
            None,
            "NH",
            constraints_doc,
        );
        let cj_nnz = self
            .low
            .constraints_jacobian
            .roots
            .iter()
            .filter(|(t, _)| matches!(t, Target::Jh(..)))
            .count();
        let constraints_jacobian = xp_kernel(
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

        let cost_outputs_jacobian = self.cost_outputs_jacobian_fn();
        let hessians = self.hessian_fns();
        let weights = self.weights_fn();
        let next_mode = self.next_mode_fn();
        quote! {
            impl tsov_runtime::model::Model<NX, NU, NP, NY, NH> for Model {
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

                #dynamics
                #dynamics_jacobian
                #dynamics_tangent
                #rk4_sensitivities
                #outputs
                #outputs_jacobian
                #cost_outputs_jacobian
                #constraints_fn
                #constraints_jacobian
                #hessians
                #weights
                #next_mode
            }
        }
    }

    fn weight(&self, w: &Weight) -> (TokenStream, bool) {
        match w {
            Weight::Value(v) => (f64_tokens(*v), false),
            Weight::Param(i) => {
                let (p, i) = (self.a("p"), self.index("param", &self.spec.params[*i].name));
                (quote!(#p[#i]), true)
            }
        }
    }

    fn weights_fn(&self) -> TokenStream {
        let s = self.spec;
        let (q, r, qt) = (self.a("q"), self.a("r"), self.a("q_terminal"));
        let mut uses_p = false;
        let mut arms = Vec::new();
        for m in &s.modes {
            let mut set = TokenStream::new();
            for (arr, ws, module, names) in [
                (
                    q,
                    &m.output_weights,
                    "output",
                    s.outputs.iter().map(|o| &o.name).collect::<Vec<_>>(),
                ),
                (
                    r,
                    &m.input_weights,
                    "input",
                    s.inputs.iter().map(|o| &o.name).collect(),
                ),
                (
                    qt,
                    &m.terminal_weights,
                    "output",
                    s.outputs.iter().map(|o| &o.name).collect(),
                ),
            ] {
                for (i, w) in ws {
                    let (w, up) = self.weight(w);
                    uses_p |= up;
                    let idx = self.index(module, names[*i]);
                    set.extend(quote!(#arr[#idx] = #w;));
                }
            }
            let m = self.index("mode", &m.name);
            arms.push((m, set));
        }
        let mode_arg = self.arg_used("mode", !arms.is_empty());
        let mut chain = TokenStream::new();
        for (k, (m, set)) in arms.iter().enumerate() {
            if k > 0 {
                chain.extend(quote!(else));
            }
            chain.extend(quote!(if #mode_arg == #m { #set }));
        }
        let pa = self.arg_used("p", uses_p);
        let mut d = String::from(
            "Cost weights per mode (`Σ q_i y_i² + Σ r_j u_j²`, terminal `q_terminal` added at k = N):\n\n",
        );
        for m in &s.modes {
            let list = |ws: &Vec<(usize, Weight)>, names: &dyn Fn(usize) -> String| -> String {
                let v: Vec<String> = ws
                    .iter()
                    .map(|(i, w)| match w {
                        Weight::Value(v) => format!("{}: {v}", names(*i)),
                        Weight::Param(p) => format!("{}: {}", names(*i), s.params[*p].name),
                    })
                    .collect();
                if v.is_empty() {
                    "none".to_string()
                } else {
                    v.join(", ")
                }
            };
            let on = |i: usize| s.outputs[i].name.clone();
            let inn = |i: usize| s.inputs[i].name.clone();
            d.push_str(&bullet(&format!(
                "`{}` (spec line {}): outputs {{{}}}, inputs {{{}}}, terminal {{{}}}{}",
                m.name,
                m.pos.line,
                list(&m.output_weights, &on),
                list(&m.input_weights, &inn),
                list(&m.terminal_weights, &on),
                if m.doc.is_empty() {
                    String::new()
                } else {
                    format!(" — {}", m.doc.trim())
                }
            )));
        }
        let d = doc(&d);
        quote! {
            #d
            fn weights(&self, #mode_arg: usize, #pa: &[f64; NP], #q: &mut [f64; NY], #r: &mut [f64; NU], #qt: &mut [f64; NY]) {
                *#q = [0.0; NY];
                *#r = [0.0; NU];
                *#qt = [0.0; NY];
                #chain
            }
        }
    }

    fn guard_fn_name(&self, c: usize, k: usize) -> Ident {
        format_ident!("guard_{}_{}", self.spec.controllers[c].name, k)
    }

    fn next_mode_fn(&self) -> TokenStream {
        let s = self.spec;
        let (x, p) = (self.a("x"), self.a("p"));
        let mode = self.a("mode");
        let controller = self.a("controller");
        let mut blocks = TokenStream::new();
        let mut any = false;
        for (ci, c) in s.controllers.iter().enumerate() {
            if c.switches.is_empty() {
                continue;
            }
            any = true;
            let cid = self.index("controller", &c.name);
            for (k, sw) in c.switches.iter().enumerate() {
                let f = self.guard_fn_name(ci, k);
                let (from, to) = (
                    self.index("mode", &s.modes[sw.from].name),
                    self.index("mode", &s.modes[sw.to].name),
                );
                blocks.extend(quote! {
                    if #controller == #cid && #mode == #from && #f(#x, #p) { return #to; }
                });
            }
            for (k, sw) in c.switches.iter().enumerate().filter(|(_, sw)| !sw.latch) {
                let f = self.guard_fn_name(ci, k);
                let (from, to) = (
                    self.index("mode", &s.modes[sw.from].name),
                    self.index("mode", &s.modes[sw.to].name),
                );
                blocks.extend(quote! {
                    if #controller == #cid && #mode == #to && !#f(#x, #p) { return #from; }
                });
            }
        }
        let (ca, xa, pa) = (
            self.arg_used("controller", any),
            self.arg_used("x", any),
            self.arg_used("p", any),
        );
        let d = doc(
            "The mode the controller should be in at measured state `x`, given it is in `mode` now. \
             The switches of the controller whose `from` is `mode` are tried in spec order and the \
             first whose guard holds wins; then a non-latching switch whose `to` is `mode` returns \
             to its `from` when its guard no longer holds. Otherwise (also for an unknown \
             controller or mode) `mode` is returned unchanged.",
        );
        quote! {
            #d
            fn next_mode(&self, #ca: usize, #mode: usize, #xa: &[f64; NX], #pa: &[f64; NP]) -> usize {
                #blocks
                #mode
            }
        }
    }

    fn guard_expr(
        &self,
        g: &Guard,
        ops: &mut std::vec::IntoIter<TokenStream>,
    ) -> (TokenStream, u8) {
        match g {
            Guard::Cmp(op, _, _) => {
                let a = ops.next().unwrap_or_default();
                let b = ops.next().unwrap_or_default();
                let t = match op {
                    CmpOp::Lt => quote!(#a < #b),
                    CmpOp::Le => quote!(#a <= #b),
                    CmpOp::Gt => quote!(#a > #b),
                    CmpOp::Ge => quote!(#a >= #b),
                };
                (t, 3)
            }
            Guard::And(a, b) => {
                let (a, pa) = self.guard_expr(a, ops);
                let (b, pb) = self.guard_expr(b, ops);
                let (a, b) = (paren(a, pa, 2), paren(b, pb, 2));
                (quote!(#a && #b), 2)
            }
            Guard::Or(a, b) => {
                let (a, pa) = self.guard_expr(a, ops);
                let (b, pb) = self.guard_expr(b, ops);
                let (a, b) = (paren(a, pa, 1), paren(b, pb, 1));
                (quote!(#a || #b), 1)
            }
            Guard::Not(a) => {
                let (a, _) = self.guard_expr(a, ops);
                (quote!(!(#a)), 4)
            }
        }
    }

    fn guard_fns(&self) -> TokenStream {
        let s = self.spec;
        let mut out = TokenStream::new();
        let mut k_all = 0;
        for (ci, c) in s.controllers.iter().enumerate() {
            for (k, sw) in c.switches.iter().enumerate() {
                let kernel = &self.low.guards[k_all];
                k_all += 1;
                let body = self.body(kernel);
                let stmts = body.stmts;
                let mut ops = body.roots.into_iter();
                let (e, _) = self.guard_expr(&sw.guard, &mut ops);
                let (xa, pa) = (
                    self.arg_used("x", body.reads.x),
                    self.arg_used("p", body.reads.p),
                );
                let f = self.guard_fn_name(ci, k);
                let d = doc(&format!(
                    "Guard of controller `{}`'s switch `{} -> {}` (spec line {}{}): `{}`.",
                    c.name,
                    s.modes[sw.from].name,
                    s.modes[sw.to].name,
                    sw.pos.line,
                    if sw.latch { ", latched" } else { "" },
                    guard_text(s, &sw.guard)
                ));
                out.extend(quote! {
                    #d
                    fn #f(#xa: &[f64; NX], #pa: &[f64; NP]) -> bool {
                        #stmts
                        #e
                    }
                });
            }
        }
        out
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
    fn cost_kernel_fns(&self) -> TokenStream {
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

    fn output_rates_fn(&self) -> TokenStream {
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
            let mut d = format!("`{}`", c.name);
            if !matches!(c.expr, Expr::Num(_)) {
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
                let c = ident(&upper(n));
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

    /// The whole module: `#[doc]`s, `#[allow]`s and `pub mod <name> { ... }`.
    pub fn module(&self, module_doc: &str, rel_path: &str, sha: &str) -> TokenStream {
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
                /// The NMPC controller for this model (SQP over the condensed problem).
                pub type Controller = tsov_runtime::Controller<Model, NX, NU, NP, NY, NH, N, TC, NW, NZ, NG, NR>;
            }
        }
    }
}

/// Rows of the function `what` names (`y`: outputs, `h`: constraints), for docs.
/// The inert states of a lowered model: those no derivative depends on, i.e. whose column of
/// `∂f/∂x` is structurally zero.
fn inert_states(low: &Lowered, nx: usize) -> Vec<bool> {
    (0..nx)
        .map(|j| {
            !low.dynamics_jacobian
                .roots
                .iter()
                .any(|(t, _)| matches!(*t, Target::Jx(_, m) if m == j))
        })
        .collect()
}

/// [`tangent_columns`] of a lowered model (`nx` states, `nu` inputs), from the structural
/// non-zeros of its `dynamics_jacobian` kernel.
fn tangent_columns_of(low: &Lowered, nx: usize, nu: usize) -> TangentColumns {
    let mut fx = vec![Vec::new(); nx];
    let mut fu = vec![Vec::new(); nx];
    for (t, _) in &low.dynamics_jacobian.roots {
        match *t {
            Target::Jx(i, m) => fx[i].push(m),
            Target::Ju(i, l) => fu[i].push(l),
            _ => {}
        }
    }
    tangent_columns(&inert_states(low, nx), nu, &fx, &fu)
}

/// The sensitivity columns of the fused RK4 kernel and where its rows can be non-zero.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct TangentColumns {
    /// Compact column of each state; `None` for an inert state (its column stays `e_j`).
    pub col_x: Vec<Option<usize>>,
    /// Compact column of each input (after the non-inert states).
    pub col_u: Vec<usize>,
    /// Number of compact columns.
    pub nc: usize,
    /// `s[i][c]`: row `i` of the accumulated sensitivity `S`, hence of every stage tangent,
    /// can be non-zero in compact column `c`.
    pub s: Vec<Vec<bool>>,
    /// `d[i][c]`: row `i` of a stage derivative `f_x T + f_u` can be non-zero in column `c`.
    pub d: Vec<Vec<bool>>,
}

/// The column sets of the stage tangents of RK4 with sensitivities, from the structural
/// non-zeros of `∂f/∂x` (`fx[i]`: the states row `i` depends on) and `∂f/∂u` (`fu[i]`: the
/// inputs). `S` starts as `[I | 0]`; a stage derivative's row `i` is
/// `Σ_{m ∈ fx[i]} f_x[i][m] T[m] + f_u[i]`, so it can be non-zero where some `T[m]` or `f_u[i]`
/// can; a stage tangent `S + c·d` and the next substep's `S + h/6 Σ w d` are non-zero where
/// `S` or a `d` is. Iterated to the least fixed point, the sets hold at every stage of every
/// substep, whatever their number (the kernel's `n` is a runtime value), and are exact for the
/// structure: a column left out is zero for every value of `x`, `u`, `p` and `h`.
pub(crate) fn tangent_columns(
    inert: &[bool],
    nu: usize,
    fx: &[Vec<usize>],
    fu: &[Vec<usize>],
) -> TangentColumns {
    let nx = inert.len();
    let mut col_x = vec![None; nx];
    let mut nc = 0usize;
    for j in 0..nx {
        if !inert[j] {
            col_x[j] = Some(nc);
            nc += 1;
        }
    }
    let col_u: Vec<usize> = (0..nu).map(|l| nc + l).collect();
    nc += nu;
    let mut s: Vec<Vec<bool>> = (0..nx)
        .map(|i| (0..nc).map(|c| col_x[i] == Some(c)).collect())
        .collect();
    let derivative = |s: &[Vec<bool>], i: usize| -> Vec<bool> {
        (0..nc)
            .map(|c| fx[i].iter().any(|&m| s[m][c]) || fu[i].iter().any(|&l| col_u[l] == c))
            .collect()
    };
    loop {
        let mut changed = false;
        for i in 0..nx {
            for (c, nz) in derivative(&s, i).into_iter().enumerate() {
                if nz && !s[i][c] {
                    s[i][c] = true;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    let d = (0..nx).map(|i| derivative(&s, i)).collect();
    TangentColumns {
        col_x,
        col_u,
        nc,
        s,
        d,
    }
}

fn rows_len(what: &str, s: &ModelSpec) -> usize {
    if what == "y" {
        s.outputs.len()
    } else {
        s.constraints.len()
    }
}

fn libm_name(f: Func) -> Ident {
    let n = match f {
        Func::Sqrt => "sqrt",
        Func::Exp => "exp",
        Func::Ln => "log",
        Func::Sin => "sin",
        Func::Cos => "cos",
        Func::Tan => "tan",
        Func::Tanh => "tanh",
        Func::Atan => "atan",
        Func::Abs => "fabs",
        Func::Atan2 => "atan2",
        Func::Hypot => "hypot",
        Func::Min => "fmin",
        Func::Max => "fmax",
        Func::Powi => "pow",
        Func::Sign | Func::Wrap => unreachable!("emitted inline"),
    };
    ident(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two decoupled subsystems (`v` driven by `w1`; `th`, `om` by `w2`) and an inert `x`
    /// reading both, like the fish's kinematics; the coefficient of `om` in `der v` is a
    /// difference of two constants.
    fn lowered(m_y: &str) -> Lowered {
        let src = format!(
            "model cols;\n\
             const M_x = 3.0;\n\
             const M_y = {m_y};\n\
             param k = 0.5;\n\
             state x;\n\
             state v;\n\
             state th;\n\
             state om;\n\
             input w1 in -1.0..=1.0;\n\
             input w2 in -1.0..=1.0;\n\
             der x = v * th;\n\
             der v = -k * v + (M_y - M_x) * om + w1;\n\
             der th = om;\n\
             der om = -om + w2;\n\
             output y = x;\n\
             horizon {{ N = 3, dt = 0.1, Tc = 1, integrator = rk4, substeps = 1 }}\n\
             mode only {{ outputs {{ y: 1.0 }} inputs {{ w1: 0.1, w2: 0.1 }} }}\n\
             controller c {{ modes only; }}\n"
        );
        let spec = tsov_model_spec::parse_str(&src, "cols.nmpc").unwrap_or_else(|e| panic!("{e}"));
        crate::lower::lower(&spec, true)
    }

    /// The columns (compact indices) set in each row.
    fn sets(rows: &[Vec<bool>]) -> Vec<Vec<usize>> {
        rows.iter()
            .map(|r| (0..r.len()).filter(|&c| r[c]).collect())
            .collect()
    }

    #[test]
    fn tangent_columns_follow_the_dependencies_to_a_fixed_point() {
        // M_x = M_y: `v` does not see `om`. Compact columns: v 0, th 1, om 2, w1 3, w2 4
        // (`x` is inert).
        let tc = tangent_columns_of(&lowered("3.0"), 4, 2);
        assert_eq!(tc.col_x, vec![None, Some(0), Some(1), Some(2)]);
        assert_eq!((tc.col_u.clone(), tc.nc), (vec![3, 4], 5));
        // v ← (v, w1); th ← om ← (om, w2): each subsystem's rows only in its own columns;
        // x reads both.
        assert_eq!(
            sets(&tc.s),
            vec![vec![0, 1, 2, 3, 4], vec![0, 3], vec![1, 2, 4], vec![2, 4]]
        );
        // A stage derivative's row reaches its dependencies' columns only: `th`'s never its
        // own identity column (no derivative of `th` depends on `th`).
        assert_eq!(
            sets(&tc.d),
            vec![vec![0, 1, 2, 3, 4], vec![0, 3], vec![2, 4], vec![2, 4]]
        );
    }

    #[test]
    fn a_coupling_adds_the_columns_it_carries() {
        // M_y ≠ M_x: `v` now depends on `om`, hence on `om`'s columns.
        let tc = tangent_columns_of(&lowered("2.0"), 4, 2);
        assert_eq!(
            sets(&tc.s),
            vec![
                vec![0, 1, 2, 3, 4],
                vec![0, 2, 3, 4],
                vec![1, 2, 4],
                vec![2, 4]
            ]
        );
        assert_eq!(
            sets(&tc.d),
            vec![
                vec![0, 1, 2, 3, 4],
                vec![0, 2, 3, 4],
                vec![2, 4],
                vec![2, 4]
            ]
        );
    }

    #[test]
    fn columns_reached_only_through_a_chain_need_the_fixed_point() {
        // a ← b ← c ← w: one pass in row order (a, b, c) misses `a`'s dependence on `w`.
        let inert = [false, false, false];
        let fx = vec![vec![1], vec![2], vec![2]];
        let fu = vec![vec![], vec![], vec![0]];
        let tc = tangent_columns(&inert, 1, &fx, &fu);
        assert_eq!(
            sets(&tc.s),
            vec![vec![0, 1, 2, 3], vec![1, 2, 3], vec![2, 3]]
        );
        assert_eq!(sets(&tc.d), vec![vec![1, 2, 3], vec![2, 3], vec![2, 3]]);
    }
}
