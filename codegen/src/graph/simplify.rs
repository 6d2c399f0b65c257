//! The constructors of [`ExprGraph`]: one per operation, each applying the local
//! simplification rules of the [module docs](super) before interning the node.

use tsov_model_spec::spec::Func;

use super::{ExprGraph, Id, Node, eval_call1, eval_call2};

impl ExprGraph {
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
}
