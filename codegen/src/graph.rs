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
//! `a` for `a ≠ 0`) and, by the NaN semantics below, a product of that zero with a NaN or
//! infinite runtime value.
//!
//! Built with [`ExprGraph::raw`], the graph applies no rule at all (only hash-consing); the
//! compiler uses that to count the operations of the naive expressions in [`crate::Stats`].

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

    /// Orders the operands of a commutative node: as written, unless the swapped node
    /// already exists (so `a + b` and `b + a` share one node) or `literal_first` asks for a
    /// literal on the left (`2 * x`, which lets `c1 (c2 x)` fold).
    fn order(&self, a: Id, b: Id, literal_first: bool, make: fn(Id, Id) -> Node) -> (Id, Id) {
        if !self.simplify {
            return (a, b);
        }
        if literal_first && self.num_value(b).is_some() && self.num_value(a).is_none() {
            return (b, a);
        }
        if !self.memo.contains_key(&make(a, b)) && self.memo.contains_key(&make(b, a)) {
            return (b, a);
        }
        (a, b)
    }

    /// `−a`
    pub fn neg(&mut self, a: Id) -> Id {
        if self.simplify {
            if let Some(v) = self.num_value(a) {
                return self.num(-v);
            }
            match self.node(a) {
                Node::Neg(x) => return x,
                Node::Sub(x, y) => return self.sub(y, x),
                _ => {}
            }
        }
        self.intern(Node::Neg(a))
    }

    /// `a + b`
    pub fn add(&mut self, a: Id, b: Id) -> Id {
        if self.simplify {
            if let Some((x, y)) = self.both_nums(a, b) {
                return self.num(x + y);
            }
            if self.is_num(b, 0.0) {
                return a;
            }
            if self.is_num(a, 0.0) {
                return b;
            }
            if let Node::Neg(y) = self.node(b) {
                return self.sub(a, y);
            }
            if let Node::Neg(x) = self.node(a) {
                return self.sub(b, x);
            }
        }
        let (a, b) = self.order(a, b, false, Node::Add);
        if self.simplify {
            // `a + (-c)` and `-c + b` for a literal c read better as `a - c`, `b - c`.
            if let Some(c) = self.num_value(b).filter(|c| *c < 0.0) {
                let pc = self.num(-c);
                return self.sub(a, pc);
            }
            if let Some(c) = self.num_value(a).filter(|c| *c < 0.0) {
                let pc = self.num(-c);
                return self.sub(b, pc);
            }
        }
        self.intern(Node::Add(a, b))
    }

    /// `a − b`
    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        if self.simplify {
            if let Some((x, y)) = self.both_nums(a, b) {
                return self.num(x - y);
            }
            if self.is_num(b, 0.0) {
                return a;
            }
            if self.is_num(a, 0.0) {
                return self.neg(b);
            }
            if a == b {
                return self.num(0.0);
            }
            if let Node::Neg(y) = self.node(b) {
                return self.add(a, y);
            }
            if let Some(c) = self.num_value(b).filter(|c| *c < 0.0) {
                let pc = self.num(-c);
                return self.add(a, pc);
            }
        }
        self.intern(Node::Sub(a, b))
    }

    /// `a · b`
    pub fn mul(&mut self, a: Id, b: Id) -> Id {
        if self.simplify {
            if let Some((x, y)) = self.both_nums(a, b) {
                return self.num(x * y);
            }
            let (a, b) = self.order(a, b, true, Node::Mul);
            if self.is_num(a, 0.0) {
                return a;
            }
            if self.is_num(a, 1.0) {
                return b;
            }
            if self.is_num(a, -1.0) {
                return self.neg(b);
            }
            if a == b {
                return self.powi(a, 2);
            }
            match (self.node(a), self.node(b)) {
                (Node::Neg(x), Node::Neg(y)) => return self.mul(x, y),
                (Node::Neg(x), _) => {
                    let m = self.mul(x, b);
                    return self.neg(m);
                }
                (_, Node::Neg(y)) => {
                    let m = self.mul(a, y);
                    return self.neg(m);
                }
                (Node::Num(c1), Node::Mul(l, r)) if self.num_value(l).is_some() => {
                    let c = self.num(f64::from_bits(c1) * self.num_value(l).unwrap_or(0.0));
                    return self.mul(c, r);
                }
                (Node::Powi(x, n), _) if x == b && n > 0 => return self.powi(x, n + 1),
                (_, Node::Powi(x, n)) if x == a && n > 0 => return self.powi(x, n + 1),
                _ => {}
            }
            if let Some(m) = self
                .sign_times_self(a, b)
                .or_else(|| self.sign_times_self(b, a))
            {
                return m;
            }
            return self.intern(Node::Mul(a, b));
        }
        self.intern(Node::Mul(a, b))
    }

    /// `sign(x)·x → |x|` and `(c·sign(x))·x → c·|x|`, the product rule's term in the
    /// derivative of a drag `c·|x|·x` (the fish's three): the value's own `c·|x|` then serves
    /// it, instead of an inline three-way sign test and two multiplications per evaluation.
    /// Exact, not only to rounding: `c·(±1)·x` and `c·|x|` are the same rounded product, and
    /// both are NaN for a NaN `x` (only the sign of a zero product can differ, at `x = −0`).
    fn sign_times_self(&mut self, a: Id, b: Id) -> Option<Id> {
        let is_sign_of_b =
            |g: &Self, n: Id| matches!(g.node(n), Node::Call1(Func::Sign, x) if x == b);
        match self.node(a) {
            Node::Call1(Func::Sign, x) if x == b => Some(self.call1(Func::Abs, b)),
            Node::Mul(l, r) if is_sign_of_b(self, r) => {
                let abs = self.call1(Func::Abs, b);
                Some(self.mul(l, abs))
            }
            Node::Mul(l, r) if is_sign_of_b(self, l) => {
                let abs = self.call1(Func::Abs, b);
                Some(self.mul(r, abs))
            }
            _ => None,
        }
    }

    /// `a / b`
    pub fn div(&mut self, a: Id, b: Id) -> Id {
        if self.simplify {
            if let Some((x, y)) = self.both_nums(a, b) {
                return self.num(x / y);
            }
            if self.is_num(a, 0.0) {
                return a;
            }
            if self.is_num(b, 1.0) {
                return a;
            }
            if self.is_num(b, -1.0) {
                return self.neg(a);
            }
            if a == b {
                return self.num(1.0);
            }
            if let Node::Neg(x) = self.node(a) {
                let d = self.div(x, b);
                return self.neg(d);
            }
            if let Node::Neg(y) = self.node(b) {
                let d = self.div(a, y);
                return self.neg(d);
            }
        }
        self.intern(Node::Div(a, b))
    }

    /// `a / b`, or 0 where `b == 0`.
    pub fn safe_div(&mut self, a: Id, b: Id) -> Id {
        if self.simplify {
            if self.is_num(a, 0.0) {
                return a;
            }
            if let Some(v) = self.num_value(b) {
                return if v == 0.0 {
                    self.num(0.0)
                } else {
                    self.div(a, b)
                };
            }
        }
        self.intern(Node::SafeDiv(a, b))
    }

    /// `aⁿ`
    pub fn powi(&mut self, a: Id, n: i32) -> Id {
        if self.simplify {
            if n == 0 {
                return self.num(1.0);
            }
            if n == 1 {
                return a;
            }
            if let Some(v) = self.num_value(a) {
                return self.num(v.powi(n));
            }
            match self.node(a) {
                Node::Powi(x, m) => {
                    if let Some(mn) = m.checked_mul(n) {
                        return self.powi(x, mn);
                    }
                }
                Node::Neg(x) if n % 2 == 0 => return self.powi(x, n),
                _ => {}
            }
        }
        self.intern(Node::Powi(a, n))
    }

    /// A one-argument function.
    pub fn call1(&mut self, f: Func, a: Id) -> Id {
        debug_assert_eq!(f.arity(), 1);
        if self.simplify {
            if let Some(v) = self.num_value(a) {
                return self.num(eval_call1(f, v));
            }
            match (f, self.node(a)) {
                (Func::Abs, Node::Neg(x)) => return self.call1(Func::Abs, x),
                (Func::Abs, Node::Call1(Func::Abs, _)) => return a,
                (Func::Sign, Node::Call1(Func::Sign, _)) => return a,
                _ => {}
            }
        }
        self.intern(Node::Call1(f, a))
    }

    /// A two-argument function.
    pub fn call2(&mut self, f: Func, a: Id, b: Id) -> Id {
        debug_assert_eq!(f.arity(), 2);
        if self.simplify {
            if let Some((x, y)) = self.both_nums(a, b) {
                return self.num(eval_call2(f, x, y));
            }
            if a == b && matches!(f, Func::Min | Func::Max) {
                return a;
            }
        }
        self.intern(Node::Call2(f, a, b))
    }

    /// `if a <= b { t } else { e }`
    pub fn select(&mut self, a: Id, b: Id, t: Id, e: Id) -> Id {
        if self.simplify {
            if t == e {
                return t;
            }
            if let Some((x, y)) = self.both_nums(a, b) {
                return if x <= y { t } else { e };
            }
        }
        self.intern(Node::Select { a, b, t, e })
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

#[cfg(test)]
mod tests {
    use super::*;

    fn g() -> (ExprGraph, Id, Id) {
        let mut g = ExprGraph::new();
        let x = g.var(Var::State(0));
        let y = g.var(Var::State(1));
        (g, x, y)
    }

    #[test]
    fn add_zero() {
        let (mut g, x, _) = g();
        let z = g.num(0.0);
        assert_eq!(g.add(x, z), x);
        assert_eq!(g.add(z, x), x);
    }
    #[test]
    fn sub_zero() {
        let (mut g, x, _) = g();
        let z = g.num(0.0);
        assert_eq!(g.sub(x, z), x);
        let nx = g.neg(x);
        assert_eq!(g.sub(z, x), nx);
    }
    #[test]
    fn sub_self_is_zero() {
        let (mut g, x, _) = g();
        let d = g.sub(x, x);
        assert!(g.is_zero(d));
    }
    #[test]
    fn mul_one() {
        let (mut g, x, _) = g();
        let one = g.num(1.0);
        assert_eq!(g.mul(x, one), x);
        assert_eq!(g.mul(one, x), x);
    }
    #[test]
    fn mul_zero_is_structural_zero() {
        let (mut g, x, _) = g();
        let z = g.num(0.0);
        let m = g.mul(x, z);
        assert!(g.is_zero(m));
    }
    #[test]
    fn mul_minus_one() {
        let (mut g, x, _) = g();
        let m1 = g.num(-1.0);
        let nx = g.neg(x);
        assert_eq!(g.mul(m1, x), nx);
    }
    #[test]
    fn sign_times_itself_is_abs() {
        let (mut g, x, y) = g();
        let s = g.call1(Func::Sign, x);
        let ax = g.call1(Func::Abs, x);
        assert_eq!(g.mul(s, x), ax);
        assert_eq!(g.mul(x, s), ax);
        // The drag's derivative term `(c·sign x)·x` becomes the value's `c·|x|`.
        let c = g.num(0.25);
        let cs = g.mul(c, s);
        let cax = g.mul(c, ax);
        assert_eq!(g.mul(cs, x), cax);
        let ys = g.mul(y, s);
        let yax = g.mul(y, ax);
        assert_eq!(g.mul(x, ys), yax);
        // Not for another variable's sign.
        let sy = g.call1(Func::Sign, y);
        let m = g.mul(sy, x);
        assert!(matches!(g.node(m), Node::Mul(..)));
    }
    #[test]
    fn sign_times_itself_equals_abs_bitwise() {
        // The rewrite is exact: (c·sign x)·x and c·|x| round to the same double.
        let sign = |x: f64| {
            if x > 0.0 {
                1.0
            } else if x < 0.0 {
                -1.0
            } else {
                0.0
            }
        };
        let mut state = 0x5eed_0004_u64;
        for _ in 0..100_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let x = f64::from_bits(state);
            let c = f64::from_bits(state.rotate_left(29) & 0xbfff_ffff_ffff_ffff);
            let (a, b) = ((c * sign(x)) * x, c * x.abs());
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()) || (a == 0.0 && b == 0.0),
                "{c:e} {x:e}"
            );
        }
    }
    #[test]
    fn double_negation() {
        let (mut g, x, _) = g();
        let n = g.neg(x);
        assert_eq!(g.neg(n), x);
    }
    #[test]
    fn neg_of_sub_swaps() {
        let (mut g, x, y) = g();
        let d = g.sub(x, y);
        let e = g.sub(y, x);
        assert_eq!(g.neg(d), e);
    }
    #[test]
    fn add_neg_is_sub() {
        let (mut g, x, y) = g();
        let ny = g.neg(y);
        let s = g.sub(x, y);
        assert_eq!(g.add(x, ny), s);
    }
    #[test]
    fn sub_neg_is_add() {
        let (mut g, x, y) = g();
        let ny = g.neg(y);
        let s = g.add(x, y);
        assert_eq!(g.sub(x, ny), s);
    }
    #[test]
    fn neg_times_neg() {
        let (mut g, x, y) = g();
        let (nx, ny) = (g.neg(x), g.neg(y));
        let m = g.mul(x, y);
        assert_eq!(g.mul(nx, ny), m);
    }
    #[test]
    fn neg_pulled_out_of_mul() {
        let (mut g, x, y) = g();
        let nx = g.neg(x);
        let m = g.mul(x, y);
        let nm = g.neg(m);
        assert_eq!(g.mul(nx, y), nm);
    }
    #[test]
    fn add_commutes() {
        let (mut g, x, y) = g();
        let a = g.add(y, x);
        assert_eq!(g.add(x, y), a);
    }
    #[test]
    fn mul_commutes() {
        let (mut g, x, y) = g();
        let a = g.mul(y, x);
        assert_eq!(g.mul(x, y), a);
    }
    #[test]
    fn hash_consing_shares() {
        let (mut g, x, y) = g();
        let a = g.call1(Func::Sin, x);
        let b = g.call1(Func::Sin, x);
        assert_eq!(a, b);
        let n = g.len();
        let _ = g.add(a, y);
        let _ = g.add(b, y);
        assert_eq!(g.len(), n + 1);
    }
    #[test]
    fn fold_arithmetic() {
        let (mut g, _, _) = g();
        let (a, b) = (g.num(2.0), g.num(3.0));
        let s = g.add(a, b);
        let m = g.mul(s, b);
        assert_eq!(g.num_value(m), Some(15.0));
    }
    #[test]
    fn fold_functions() {
        let (mut g, _, _) = g();
        let four = g.num(4.0);
        let s = g.call1(Func::Sqrt, four);
        assert_eq!(g.num_value(s), Some(2.0));
    }
    #[test]
    fn fold_nested_literal_factor() {
        let (mut g, x, _) = g();
        let (two, three) = (g.num(2.0), g.num(3.0));
        let m = g.mul(three, x);
        let six = g.num(6.0);
        let expect = g.mul(six, x);
        assert_eq!(g.mul(two, m), expect);
    }
    #[test]
    fn div_one() {
        let (mut g, x, _) = g();
        let one = g.num(1.0);
        assert_eq!(g.div(x, one), x);
    }
    #[test]
    fn zero_div() {
        let (mut g, x, _) = g();
        let z = g.num(0.0);
        let d = g.div(z, x);
        assert!(g.is_zero(d));
    }
    #[test]
    fn div_self() {
        let (mut g, x, _) = g();
        let d = g.div(x, x);
        assert_eq!(g.num_value(d), Some(1.0));
    }
    #[test]
    fn x_times_x_is_square() {
        let (mut g, x, _) = g();
        let p = g.powi(x, 2);
        assert_eq!(g.mul(x, x), p);
    }
    #[test]
    fn powi_times_x() {
        let (mut g, x, _) = g();
        let (p2, p3) = (g.powi(x, 2), g.powi(x, 3));
        assert_eq!(g.mul(p2, x), p3);
    }
    #[test]
    fn powi_zero_one() {
        let (mut g, x, _) = g();
        let p0 = g.powi(x, 0);
        assert_eq!(g.num_value(p0), Some(1.0));
        assert_eq!(g.powi(x, 1), x);
    }
    #[test]
    fn powi_of_powi() {
        let (mut g, x, _) = g();
        let (p2, p6) = (g.powi(x, 2), g.powi(x, 6));
        assert_eq!(g.powi(p2, 3), p6);
    }
    #[test]
    fn powi_even_of_neg() {
        let (mut g, x, _) = g();
        let nx = g.neg(x);
        let p = g.powi(x, 2);
        assert_eq!(g.powi(nx, 2), p);
    }
    #[test]
    fn powi_folds() {
        let (mut g, _, _) = g();
        let three = g.num(3.0);
        let p = g.powi(three, 2);
        assert_eq!(g.num_value(p), Some(9.0));
    }
    #[test]
    fn abs_of_neg() {
        let (mut g, x, _) = g();
        let nx = g.neg(x);
        let a = g.call1(Func::Abs, x);
        assert_eq!(g.call1(Func::Abs, nx), a);
    }
    #[test]
    fn abs_of_abs() {
        let (mut g, x, _) = g();
        let a = g.call1(Func::Abs, x);
        assert_eq!(g.call1(Func::Abs, a), a);
    }
    #[test]
    fn min_self() {
        let (mut g, x, _) = g();
        assert_eq!(g.call2(Func::Min, x, x), x);
    }
    #[test]
    fn select_equal_branches() {
        let (mut g, x, y) = g();
        let z = g.num(0.0);
        assert_eq!(g.select(x, y, z, z), z);
    }
    #[test]
    fn select_literal_condition() {
        let (mut g, x, y) = g();
        let (one, two) = (g.num(1.0), g.num(2.0));
        assert_eq!(g.select(one, two, x, y), x);
        assert_eq!(g.select(two, one, x, y), y);
    }
    #[test]
    fn safe_div_by_zero_literal() {
        let (mut g, x, _) = g();
        let z = g.num(0.0);
        let d = g.safe_div(x, z);
        assert!(g.is_zero(d));
    }
    #[test]
    fn constant_zero_is_structural_and_nonzero_constant_stays_symbolic() {
        // Constants 0: a = 3, 1: b = 3, 2: c = 2, 3: z = 0 (the fish's M_x = M_y).
        let mut g = ExprGraph::with_consts(vec![3.0, 3.0, 2.0, 0.0]);
        let x = g.var(Var::State(0));
        let (a, b, c) = (
            g.var(Var::Const(0)),
            g.var(Var::Const(1)),
            g.var(Var::Const(2)),
        );
        let d = g.sub(b, a);
        assert!(g.is_zero(d), "b - a = 0 exactly");
        let q = g.div(d, c);
        let dx = g.mul(q, x);
        assert!(g.is_zero(dx), "its products vanish");
        let plus = g.add(dx, x);
        assert_eq!(plus, x, "and its sums are the other operand");
        // A zero-valued constant is itself a structural zero.
        let z = g.var(Var::Const(3));
        assert!(g.is_zero(z));
        // A non-zero constant subexpression keeps its symbols (c - a = -1, not `-1.0`).
        let e = g.sub(c, a);
        assert!(matches!(g.node(e), Node::Sub(l, r) if l == c && r == a));
        assert_eq!(g.constant(e), Some(-1.0));
        let ex = g.mul(e, x);
        assert!(matches!(g.node(ex), Node::Mul(l, r) if l == e && r == x));
        assert_eq!(g.constant(ex), None, "a state is not constant");
    }
    #[test]
    fn constants_are_not_evaluated_without_values_or_in_a_raw_graph() {
        let mut g = ExprGraph::new();
        let (a, b) = (g.var(Var::Const(0)), g.var(Var::Const(1)));
        let d = g.sub(b, a);
        assert!(matches!(g.node(d), Node::Sub(..)));
        let mut r = ExprGraph::raw();
        let x = r.var(Var::State(0));
        let z = r.num(0.0);
        let zz = r.add(z, z);
        let m = r.mul(zz, x);
        assert!(matches!(r.node(zz), Node::Add(..)));
        assert!(matches!(r.node(m), Node::Mul(..)));
    }
    #[test]
    fn parameters_are_never_constant() {
        // `p - p` folds by the `x - x` rule, but `p0 - p1` does not, whatever the values.
        let mut g = ExprGraph::with_consts(vec![1.0]);
        let (p0, p1) = (g.var(Var::Param(0)), g.var(Var::Param(1)));
        let d = g.sub(p0, p1);
        assert!(matches!(g.node(d), Node::Sub(..)));
        assert_eq!(g.constant(d), None);
    }
    #[test]
    fn raw_graph_keeps_everything() {
        let mut g = ExprGraph::raw();
        let x = g.var(Var::State(0));
        let z = g.num(0.0);
        let m = g.mul(x, z);
        assert!(matches!(g.node(m), Node::Mul(..)));
    }
    #[test]
    fn children_precede_parents() {
        let (mut g, x, y) = g();
        let a = g.add(x, y);
        let s = g.call1(Func::Sin, a);
        let _ = g.mul(s, a);
        for (i, n) in g.nodes().iter().enumerate() {
            assert!(n.children().iter().all(|c| c.index() < i));
        }
    }
    #[test]
    fn counts_tree_and_dag() {
        let (mut g, x, y) = g();
        let a = g.add(x, y);
        let s = g.call1(Func::Sin, a);
        let m = g.mul(s, a);
        assert_eq!(g.tree_ops(&[m]), 4);
        assert_eq!(g.dag_ops(&[m]), 3);
    }
}
