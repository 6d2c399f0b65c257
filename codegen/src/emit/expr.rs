//! Tapes: a kernel's roots as straight-line code over the shared graph.
//!
//! [`Emitter::body`] decides which nodes get a `let` (used more than once, named by the spec,
//! or needed twice by their own emitted form) and renders every other node inline into its
//! parent, with the parentheses its precedence needs.

use std::collections::{BTreeMap, BTreeSet};

use proc_macro2::{Ident, TokenStream};
use quote::{ToTokens, format_ident, quote};
use tsov_model_spec::spec::Func;

use super::{Body, Emitter, Reads, paren};
use crate::graph::{Id, Node, Var};
use crate::literal::{f64_is_negated, f64_tokens, ident};
use crate::lower::Kernel;

impl Emitter<'_> {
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
                self.uses_div_or_zero.set(true);
                let (a, b) = (r(a, 0), r(b, 0));
                (quote!(div_or_zero(#a, #b)), 4)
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

    /// Which nodes of `ids`' tape are reached, how often each is used, which must get a
    /// `let` whatever their uses, which leaves are read, and the `sin`/`cos` pairs.
    fn plan(&self, ids: &[Id]) -> Plan {
        let g = &self.low.graph;
        let reach = g.reachable(ids);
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
            // Operands their emitted form reads more than once.
            match *node {
                Node::Powi(a, m) if m.unsigned_abs() >= 2 => forced[a.index()] = true,
                Node::Call1(Func::Wrap | Func::Sign, a) => forced[a.index()] = true,
                _ => {}
            }
        }
        for id in ids {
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
        Plan {
            reach,
            uses,
            forced,
            vars,
            partner,
        }
    }

    /// The arrays destructured into the spec's names (`_` for the entries not read).
    fn destructuring(&self, vars: &BTreeSet<Var>) -> (TokenStream, Reads) {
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
        let s = self.spec;
        if reads.u {
            stmts.extend(destructure(
                s.inputs.iter().map(|s| &s.name).collect(),
                Var::Input,
                self.a("u"),
            ));
        }
        if reads.x {
            stmts.extend(destructure(
                s.states.iter().map(|s| &s.name).collect(),
                Var::State,
                self.a("x"),
            ));
        }
        if reads.p {
            stmts.extend(destructure(
                s.params.iter().map(|s| &s.name).collect(),
                Var::Param,
                self.a("p"),
            ));
        }
        (stmts, reads)
    }

    /// The name of the `let` of node `i`: its spec name; for a one-argument function of a
    /// state, input or parameter, the function and the variable (`sin_psi`, `abs_u`) unless
    /// a spec name takes that; else the next temporary (`t0`, `t1`, ... counted by `k`).
    fn let_name(&self, i: usize, k: &mut usize) -> Ident {
        let id = Id::from_index(i);
        if let Some(s) = self.low.names.get(&id) {
            return ident(s);
        }
        if let Node::Call1(f, a) = self.low.graph.node(id) {
            let s = self.spec;
            let var = match self.low.graph.node(a) {
                Node::Var(Var::State(j)) => Some(&s.states[j].name),
                Node::Var(Var::Input(j)) => Some(&s.inputs[j].name),
                Node::Var(Var::Param(j)) => Some(&s.params[j].name),
                _ => None,
            };
            if let Some(v) = var {
                let name = format!("{}_{v}", f.name());
                if !self.spec_name(&name) {
                    return ident(&name);
                }
            }
        }
        *k += 1;
        format_ident!("{}{}", self.temp_prefix, *k - 1)
    }

    /// Straight-line code for `kernel`: the arrays it reads destructured, one `let` per node
    /// that needs one (in graph order, so children before parents), and the expression of
    /// every root.
    pub(super) fn body(&self, kernel: &Kernel) -> Body {
        let g = &self.low.graph;
        let ids = kernel.ids();
        let plan = self.plan(&ids);
        let (mut stmts, reads) = self.destructuring(&plan.vars);
        let mut bound: Vec<Option<Ident>> = vec![None; g.len()];
        let mut k = 0usize;
        for i in 0..g.len() {
            if !plan.reach[i] || g.nodes()[i].is_leaf() || bound[i].is_some() {
                continue;
            }
            let id = Id::from_index(i);
            if let Some((si, ci)) = plan.partner[i] {
                let (sn, cn) = (self.let_name(si, &mut k), self.let_name(ci, &mut k));
                let arg = match g.node(id) {
                    Node::Call1(_, a) => self.reference(a, &bound).0,
                    _ => unreachable!("partner nodes are sin/cos calls"),
                };
                stmts.extend(quote!(let (#sn, #cn) = tsov_runtime::math::sincos(#arg);));
                bound[si] = Some(sn);
                bound[ci] = Some(cn);
                continue;
            }
            if plan.uses[i] > 1 || self.low.names.contains_key(&id) || plan.forced[i] {
                let (e, _) = self.render(id, &bound);
                let name = self.let_name(i, &mut k);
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
}

/// What [`Emitter::body`] needs to know of the nodes of one tape.
struct Plan {
    /// The node is reachable from the tape's roots.
    reach: Vec<bool>,
    /// Uses by reachable parents and by the roots.
    uses: Vec<u32>,
    /// The node gets a `let` whatever its uses (its parent's emitted form reads it twice,
    /// or it is half of a `sincos` pair).
    forced: Vec<bool>,
    /// The leaves read.
    vars: BTreeSet<Var>,
    /// For a `sin` or `cos` node whose partner is reached too: `(sin, cos)`.
    partner: Vec<Option<(usize, usize)>>,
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
