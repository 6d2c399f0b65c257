//! The hash-consed expression DAG the compiler works on.
//!
//! An [`ExprGraph`] is an arena of [`Node`]s addressed by [`Id`]s (`u32` newtypes), in the
//! manner of egg's `RecExpr`. **Invariant: children precede parents** — every `Id` stored in
//! a node is smaller than the node's own `Id` — so a forward pass over the arena is a
//! topological order, and evaluation, differentiation and emission never recurse into
//! cycles. Nodes are hash-consed through a memo map: building the same node twice returns
//! the same `Id`, which gives common-subexpression elimination across every expression in
//! the graph for free.
//!
//! # Simplification on construction
//!
//! When the graph is built with simplification on (the default, [`ExprGraph::new`]), every
//! constructor applies a small set of local rules before interning (CasADi style):
//!
//! - constant folding of operators and functions whose arguments are all literals;
//! - `x + 0 = x`, `0 + x = x`, `x − 0 = x`, `0 − x = −x`, `x − x = 0`, `a + (−b) = a − b`,
//!   `a − (−b) = a + b`;
//! - `x · 1 = x`, `x · (−1) = −x`, `x · 0 = 0`, `(−a)(−b) = ab`, `(−a) b = −(ab)`,
//!   `c1 (c2 x) = (c1 c2) x`, `x · x = x²`, `xⁿ · x = xⁿ⁺¹`;
//! - `x / 1 = x`, `x / (−1) = −x`, `0 / x = 0`, `x / x = 1`, `(−a) / b = −(a / b)`;
//! - `−(−x) = x`, `−(a − b) = b − a`;
//! - `x⁰ = 1`, `x¹ = x`, `(xᵐ)ⁿ = xᵐⁿ`, `(−x)ⁿ = xⁿ` for even `n`;
//! - `|−x| = |x|`, `||x|| = |x|`, `min(x, x) = max(x, x) = x`, `select` with equal
//!   branches or literal operands collapses.
//!
//! Commutative operators keep their operands as written (the emitted code reads like the
//! spec), except that `b + a` reuses an existing `a + b` node and products put a literal
//! factor first (`2 · x`). Swapping operands of `+` and `·` is exact in IEEE arithmetic;
//! no rule re-associates, so the generated code rounds exactly as the spec's expressions
//! (and the interpreter) do, apart from folded literals and the `libm` functions.
//!
//! **NaN semantics.** The rules are those of real arithmetic, not IEEE 754: `x · 0`, `0 / x`
//! and `x − x` fold to `0` and `x / x` to `1` even though IEEE gives NaN for a NaN or
//! infinite `x` (or `x = 0` in `0 / x`, `x / x`). This is deliberate: a structural zero must
//! stay zero, so that a derivative through an inactive branch or a constant factor never
//! becomes `0 · NaN` at run time. All other operations keep IEEE semantics.
//!
//! # Constant subexpressions that are exactly zero
//!
//! Built with [`ExprGraph::with_consts`], the graph also knows the values of the spec's named
//! constants ([`Var::Const`]) and evaluates every node whose leaves are all literals or named
//! constants (never runtime parameters, states or inputs) as it is built. A node whose value
//! is exactly zero (either sign) becomes the literal `0`, a structural zero, so that the
//! rules above remove its products and sums and the Jacobian and Hessian sparsity patterns
//! lose the entries it would keep (the fish's `(M_y − M_x) / Λ_z` with `M_x = M_y`). A
//! constant subexpression with any other value stays symbolic (`K_x / M_x`, not its folded
//! value): the output stays readable and rounds as the spec's expression does. Replacing an
//! exact zero changes no result except the sign of a zero (`0 · v` is `±0`, `a + ±0` is
//! `a` for `a ≠ 0`) and, by the NaN semantics above, a product of that zero with a NaN or
//! infinite runtime value.
//!
//! Built with [`ExprGraph::raw`], the graph applies no rule at all (only hash-consing); the
//! compiler uses that to count the operations of the naive expressions in [`crate::Stats`].

mod simplify;
#[cfg(test)]
mod tests;

use std::collections::HashMap;

use tsov_model_spec::spec::Func;

/// Index of a node in an [`ExprGraph`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Id(u32);

impl Id {
    /// The id of the node at arena position `i` (crate-internal: ids come from the graph).
    pub(crate) fn from_index(i: usize) -> Id {
        Id(u32::try_from(i).expect("expression graph exceeds u32 ids"))
    }

    /// Position in the arena.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A symbolic leaf: a named value the generated code reads by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Var {
    /// A named spec constant (emitted as its `const`, not folded, for readability).
    Const(usize),
    /// A runtime parameter.
    Param(usize),
    /// A state.
    State(usize),
    /// An input.
    Input(usize),
}

/// One node of the DAG. Children are [`Id`]s of earlier nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A literal, stored as its bit pattern (NaN canonicalised) so nodes can be hashed.
    Num(u64),
    /// A named leaf.
    Var(Var),
    /// `−a`
    Neg(Id),
    /// `a + b`
    Add(Id, Id),
    /// `a − b`
    Sub(Id, Id),
    /// `a · b`
    Mul(Id, Id),
    /// `a / b`
    Div(Id, Id),
    /// `a / b`, or `0` where `b == 0` (derivatives of `sqrt`, `hypot`, `atan2` at their
    /// non-differentiable point: the value there is a valid subgradient or, for `atan2` at
    /// the origin, the conventional 0).
    SafeDiv(Id, Id),
    /// `aⁿ` for an integer `n`.
    Powi(Id, i32),
    /// A one-argument function (`sqrt`, `exp`, `ln`, `sin`, `cos`, `tan`, `tanh`, `atan`,
    /// `abs`, `sign`, `wrap`).
    Call1(Func, Id),
    /// A two-argument function (`atan2(y, x)`, `hypot`, `min`, `max`).
    Call2(Func, Id, Id),
    /// `if a <= b { t } else { e }`: the derivative of `min`/`max`.
    Select {
        /// Left side of the comparison.
        a: Id,
        /// Right side of the comparison.
        b: Id,
        /// Value when `a <= b`.
        t: Id,
        /// Value otherwise (also when the comparison is NaN).
        e: Id,
    },
}

impl Node {
    /// The node's children, in order.
    pub fn children(&self) -> Vec<Id> {
        match *self {
            Node::Num(_) | Node::Var(_) => vec![],
            Node::Neg(a) | Node::Powi(a, _) | Node::Call1(_, a) => vec![a],
            Node::Add(a, b)
            | Node::Sub(a, b)
            | Node::Mul(a, b)
            | Node::Div(a, b)
            | Node::SafeDiv(a, b)
            | Node::Call2(_, a, b) => vec![a, b],
            Node::Select { a, b, t, e } => vec![a, b, t, e],
        }
    }

    /// True for literals and named leaves (no operation).
    pub fn is_leaf(&self) -> bool {
        matches!(self, Node::Num(_) | Node::Var(_))
    }
}

fn bits(v: f64) -> u64 {
    if v.is_nan() {
        f64::NAN.to_bits()
    } else {
        v.to_bits()
    }
}

/// `sign(a)`: −1, 0 or 1 (0 also for NaN), as the spec language defines it.
pub fn sign(a: f64) -> f64 {
    if a > 0.0 {
        1.0
    } else if a < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The value of a one-argument function (used for constant folding and by [`ExprGraph::eval`]).
pub fn eval_call1(f: Func, a: f64) -> f64 {
    match f {
        Func::Sqrt => a.sqrt(),
        Func::Exp => a.exp(),
        Func::Ln => a.ln(),
        Func::Sin => a.sin(),
        Func::Cos => a.cos(),
        Func::Tan => a.tan(),
        Func::Tanh => a.tanh(),
        Func::Atan => a.atan(),
        Func::Abs => a.abs(),
        Func::Sign => sign(a),
        Func::Wrap => a.sin().atan2(a.cos()),
        Func::Atan2 | Func::Hypot | Func::Min | Func::Max | Func::Powi => f64::NAN,
    }
}

/// The value of a two-argument function.
pub fn eval_call2(f: Func, a: f64, b: f64) -> f64 {
    match f {
        Func::Atan2 => a.atan2(b),
        Func::Hypot => a.hypot(b),
        Func::Min => a.min(b),
        Func::Max => a.max(b),
        _ => f64::NAN,
    }
}

/// `a / b`, or 0 where `b == 0`.
pub fn safe_div(a: f64, b: f64) -> f64 {
    if b == 0.0 { 0.0 } else { a / b }
}

/// A hash-consed expression DAG; see the [module docs](self) for its invariant and rules.
#[derive(Clone, Debug)]
pub struct ExprGraph {
    nodes: Vec<Node>,
    memo: HashMap<Node, Id>,
    simplify: bool,
    /// Values of the named constants (empty: unknown, nothing is evaluated).
    consts: Vec<f64>,
    /// Per node, its value when every leaf below it is a literal or a known constant.
    cval: Vec<Option<f64>>,
}

impl Default for ExprGraph {
    fn default() -> Self {
        Self::new()
    }
}

impl ExprGraph {
    /// An empty graph that simplifies on construction.
    pub fn new() -> Self {
        ExprGraph {
            nodes: Vec::new(),
            memo: HashMap::new(),
            simplify: true,
            consts: Vec::new(),
            cval: Vec::new(),
        }
    }

    /// An empty simplifying graph that knows the values of the named constants
    /// (`consts[i]` is [`Var::Const`]`(i)`): constant subexpressions that evaluate to exactly
    /// zero become structural zeros (see the [module docs](self)).
    pub fn with_consts(consts: Vec<f64>) -> Self {
        ExprGraph {
            consts,
            ..Self::new()
        }
    }

    /// An empty graph that only hash-conses (no folding, no rules): the naive baseline.
    pub fn raw() -> Self {
        ExprGraph {
            simplify: false,
            ..Self::new()
        }
    }

    /// Whether the constructors simplify.
    pub fn simplifies(&self) -> bool {
        self.simplify
    }

    /// Number of nodes in the arena.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when the arena is empty.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The node behind `id`.
    pub fn node(&self, id: Id) -> Node {
        self.nodes[id.index()]
    }

    /// Every node, children before parents.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    fn intern(&mut self, node: Node) -> Id {
        if let Some(&id) = self.memo.get(&node) {
            return id;
        }
        debug_assert!(node.children().iter().all(|c| c.index() < self.nodes.len()));
        let cval = self.constant_value(&node);
        // An exact zero computed from constants alone is a structural zero. Literals are
        // left alone (`-0.0` stays a literal), and so is everything of a raw graph.
        if self.simplify && !matches!(node, Node::Num(_)) && cval == Some(0.0) {
            return self.num(0.0);
        }
        let id = Id(u32::try_from(self.nodes.len()).expect("expression graph exceeds u32 ids"));
        self.nodes.push(node);
        self.cval.push(cval);
        self.memo.insert(node, id);
        id
    }

    /// The value of `node` if all its leaves are literals or known named constants, with the
    /// semantics of [`ExprGraph::eval`].
    fn constant_value(&self, node: &Node) -> Option<f64> {
        let v = |id: Id| self.cval[id.index()];
        Some(match *node {
            Node::Num(b) => f64::from_bits(b),
            Node::Var(Var::Const(i)) => *self.consts.get(i)?,
            Node::Var(_) => return None,
            Node::Neg(a) => -v(a)?,
            Node::Add(a, b) => v(a)? + v(b)?,
            Node::Sub(a, b) => v(a)? - v(b)?,
            Node::Mul(a, b) => v(a)? * v(b)?,
            Node::Div(a, b) => v(a)? / v(b)?,
            Node::SafeDiv(a, b) => safe_div(v(a)?, v(b)?),
            Node::Powi(a, n) => v(a)?.powi(n),
            Node::Call1(f, a) => eval_call1(f, v(a)?),
            Node::Call2(f, a, b) => eval_call2(f, v(a)?, v(b)?),
            Node::Select { a, b, t, e } => {
                if v(a)? <= v(b)? {
                    v(t)?
                } else {
                    v(e)?
                }
            }
        })
    }

    /// The value of `id` when it depends on literals and named constants only (a graph built
    /// by [`ExprGraph::with_consts`]; `None` for anything reading a parameter, state or
    /// input, and for every named constant of a graph that does not know their values).
    pub fn constant(&self, id: Id) -> Option<f64> {
        self.cval[id.index()]
    }

    /// The literal value of `id`, if it is a literal.
    pub fn num_value(&self, id: Id) -> Option<f64> {
        match self.node(id) {
            Node::Num(b) => Some(f64::from_bits(b)),
            _ => None,
        }
    }

    fn is_num(&self, id: Id, v: f64) -> bool {
        self.simplify && self.num_value(id) == Some(v)
    }

    /// True when `id` is the literal 0 (structural zero).
    pub fn is_zero(&self, id: Id) -> bool {
        self.num_value(id) == Some(0.0)
    }

    /// A literal.
    pub fn num(&mut self, v: f64) -> Id {
        self.intern(Node::Num(bits(v)))
    }

    /// A named leaf.
    pub fn var(&mut self, v: Var) -> Id {
        self.intern(Node::Var(v))
    }

    fn both_nums(&self, a: Id, b: Id) -> Option<(f64, f64)> {
        if !self.simplify {
            return None;
        }
        Some((self.num_value(a)?, self.num_value(b)?))
    }

    /// Evaluates every node up to `root` with the leaf values given by `var` (IEEE
    /// semantics, `std` math; the test oracle of the simplifier and differentiator).
    pub fn eval(&self, root: Id, var: &dyn Fn(Var) -> f64) -> f64 {
        let mut val = vec![0.0; root.index() + 1];
        for (i, node) in self.nodes[..=root.index()].iter().enumerate() {
            let v = |id: Id| val[id.index()];
            val[i] = match *node {
                Node::Num(b) => f64::from_bits(b),
                Node::Var(x) => var(x),
                Node::Neg(a) => -v(a),
                Node::Add(a, b) => v(a) + v(b),
                Node::Sub(a, b) => v(a) - v(b),
                Node::Mul(a, b) => v(a) * v(b),
                Node::Div(a, b) => v(a) / v(b),
                Node::SafeDiv(a, b) => safe_div(v(a), v(b)),
                Node::Powi(a, n) => v(a).powi(n),
                Node::Call1(f, a) => eval_call1(f, v(a)),
                Node::Call2(f, a, b) => eval_call2(f, v(a), v(b)),
                Node::Select { a, b, t, e } => {
                    if v(a) <= v(b) {
                        v(t)
                    } else {
                        v(e)
                    }
                }
            };
        }
        val[root.index()]
    }

    /// Marks every node reachable from `roots`.
    pub fn reachable(&self, roots: &[Id]) -> Vec<bool> {
        let mut seen = vec![false; self.nodes.len()];
        for r in roots {
            seen[r.index()] = true;
        }
        for i in (0..self.nodes.len()).rev() {
            if seen[i] {
                for c in self.nodes[i].children() {
                    seen[c.index()] = true;
                }
            }
        }
        seen
    }

    /// Operations (non-leaf nodes) in the DAG reachable from `roots`: what the emitted code
    /// computes after common-subexpression elimination.
    pub fn dag_ops(&self, roots: &[Id]) -> u64 {
        let seen = self.reachable(roots);
        self.nodes
            .iter()
            .zip(&seen)
            .filter(|(n, s)| **s && !n.is_leaf())
            .count() as u64
    }

    /// Operations in the expression *trees* of `roots`, every shared subexpression counted
    /// once per use (saturating): what the expressions cost without any sharing.
    pub fn tree_ops(&self, roots: &[Id]) -> u64 {
        let mut ops = vec![0u64; self.nodes.len()];
        for (i, node) in self.nodes.iter().enumerate() {
            if !node.is_leaf() {
                ops[i] = node
                    .children()
                    .iter()
                    .fold(1u64, |acc, c| acc.saturating_add(ops[c.index()]));
            }
        }
        roots
            .iter()
            .fold(0u64, |acc, r| acc.saturating_add(ops[r.index()]))
    }
}
