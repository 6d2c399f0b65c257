//! Lowering a validated [`ModelSpec`] into one [`ExprGraph`], and building the kernels
//! (sets of root expressions) the emitter turns into functions.

use std::collections::BTreeMap;

use tsov_model_spec::spec::{BinOp, Expr, Guard, ModelSpec, UnOp};

use crate::diff::Differentiator;
#[cfg(test)]
use crate::graph::Node;
use crate::graph::{ExprGraph, Id, Var};

/// Where a kernel writes one root.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Target {
    /// `xdot[i]`
    Xdot(usize),
    /// `jx[i][j] = ∂f_i/∂x_j`
    Jx(usize, usize),
    /// `ju[i][j] = ∂f_i/∂u_j`
    Ju(usize, usize),
    /// `y[i]`
    Y(usize),
    /// `jy[i][j]`
    Jy(usize, usize),
    /// `h[i]`
    H(usize),
    /// `jh[i][j]`
    Jh(usize, usize),
    /// `ydot[i]`
    Ydot(usize),
    /// An operand of a guard comparison (the `k`-th, in guard order).
    GuardOperand(usize),
    /// `∂²f_i/∂z_a∂z_b` with `z = (x, u)` (`a <= b`, inputs after the states): a root of
    /// [`Lowered::dynamics_hessian`], contracted with a runtime multiplier when emitted.
    Fzz(usize, usize, usize),
    /// `∂²y_i/∂x_a∂x_b` (`a <= b`), a root of [`Lowered::outputs_hessian`].
    Yxx(usize, usize, usize),
    /// `∂²h_i/∂x_a∂x_b` (`a <= b`), a root of [`Lowered::constraints_hessian`].
    Hxx(usize, usize, usize),
    /// `z[i]`, measurement `i`.
    Z(usize),
    /// `jz[i][j] = ∂z_i/∂x_j`.
    Jz(usize, usize),
    /// `sz[i]`, the noise standard deviation of measurement `i`.
    Sz(usize),
    /// `sq[i]`, the process-noise intensity of state `i`.
    Sq(usize),
}

/// A kernel: named roots that one generated function computes, sharing subexpressions.
#[derive(Clone, Debug)]
pub struct Kernel {
    /// Roots in emission order. Structural zeros of Jacobians are already left out.
    pub roots: Vec<(Target, Id)>,
}

impl Kernel {
    /// The root ids.
    pub fn ids(&self) -> Vec<Id> {
        self.roots.iter().map(|(_, id)| *id).collect()
    }
}

/// `y`, `∂y/∂x` restricted to the outputs a group of modes weighs (stage or terminal): the
/// linearisation's kernel for those modes, without the report-only outputs (an `atan2` the
/// supervisor or a plot reads costs as much as the cost's own outputs).
#[derive(Clone, Debug)]
pub struct CostKernel {
    /// The modes (indices into `spec.modes`) that weigh exactly `outputs`.
    pub modes: Vec<usize>,
    /// The weighted outputs, ascending.
    pub outputs: Vec<usize>,
    /// Their values and Jacobian rows.
    pub kernel: Kernel,
}

/// The lowered model: one graph holding every expression, the spec names of nodes that
/// came from `let`s and `output`s, and the kernels.
#[derive(Debug)]
pub struct Lowered {
    /// The graph.
    pub graph: ExprGraph,
    /// Spec names of let/output nodes (the first name given to a node wins).
    pub names: BTreeMap<Id, String>,
    /// `f`.
    pub dynamics: Kernel,
    /// `f`, `∂f/∂x`, `∂f/∂u`.
    pub dynamics_jacobian: Kernel,
    /// `y`.
    pub outputs: Kernel,
    /// `y`, `∂y/∂x`.
    pub outputs_jacobian: Kernel,
    /// One kernel per distinct set of weighted outputs that is a strict subset of all
    /// outputs (modes weighing every output use `outputs_jacobian`), in mode order.
    pub cost_outputs_jacobian: Vec<CostKernel>,
    /// `h`.
    pub constraints: Kernel,
    /// `h`, `∂h/∂x`.
    pub constraints_jacobian: Kernel,
    /// `dy/dt = ∂y/∂x · f`.
    pub output_rates: Kernel,
    /// One kernel per controller switch (controller order, then switch order): the
    /// operands of the guard's comparisons.
    pub guards: Vec<Kernel>,
    /// The second derivatives of `f` in `z = (x, u)` (upper triangle, structural zeros left
    /// out), for the exact Hessian's second-order adjoint.
    pub dynamics_hessian: Kernel,
    /// The second derivatives of `y` in `x` (upper triangle).
    pub outputs_hessian: Kernel,
    /// The second derivatives of `h` in `x` (upper triangle).
    pub constraints_hessian: Kernel,
    /// The measurements `z` (empty without an estimation model).
    pub measurements: Kernel,
    /// `z`, `∂z/∂x`.
    pub measurements_jacobian: Kernel,
    /// The measurement-noise standard deviations.
    pub measurement_noise: Kernel,
    /// The process-noise intensities (every state, zeros included).
    pub process_noise: Kernel,
}

struct Lowerer<'a> {
    spec: &'a ModelSpec,
    g: ExprGraph,
    lets: Vec<Option<Id>>,
    outputs: Vec<Option<Id>>,
    names: BTreeMap<Id, String>,
}

impl Lowerer<'_> {
    fn name(&mut self, id: Id, name: &str) {
        if !self.g.node(id).is_leaf() {
            self.names.entry(id).or_insert_with(|| name.to_string());
        }
    }

    fn let_id(&mut self, i: usize) -> Id {
        if let Some(id) = self.lets[i] {
            return id;
        }
        let spec = self.spec;
        let id = self.expr(&spec.lets[i].expr);
        self.lets[i] = Some(id);
        self.name(id, &spec.lets[i].name);
        id
    }

    fn output_id(&mut self, i: usize) -> Id {
        if let Some(id) = self.outputs[i] {
            return id;
        }
        let spec = self.spec;
        let id = self.expr(&spec.outputs[i].expr);
        self.outputs[i] = Some(id);
        self.name(id, &spec.outputs[i].name);
        id
    }

    fn expr(&mut self, e: &Expr) -> Id {
        match e {
            Expr::Num(v) => self.g.num(*v),
            Expr::Const(i) => self.g.var(Var::Const(*i)),
            Expr::Param(i) => self.g.var(Var::Param(*i)),
            Expr::State(i) => self.g.var(Var::State(*i)),
            Expr::Input(i) => self.g.var(Var::Input(*i)),
            Expr::Let(i) => self.let_id(*i),
            Expr::Output(i) => self.output_id(*i),
            Expr::Unary(UnOp::Neg, a) => {
                let a = self.expr(a);
                self.g.neg(a)
            }
            Expr::Binary(op, a, b) => {
                let (a, b) = (self.expr(a), self.expr(b));
                match op {
                    BinOp::Add => self.g.add(a, b),
                    BinOp::Sub => self.g.sub(a, b),
                    BinOp::Mul => self.g.mul(a, b),
                    BinOp::Div => self.g.div(a, b),
                }
            }
            Expr::Call(f, args) => {
                let ids: Vec<Id> = args.iter().map(|a| self.expr(a)).collect();
                match (f.arity(), ids.as_slice()) {
                    (1, [a]) => self.g.call1(*f, *a),
                    (2, [a, b]) => self.g.call2(*f, *a, *b),
                    _ => unreachable!("validated spec: {} has arity {}", f.name(), f.arity()),
                }
            }
            Expr::Powi(a, n) => {
                let a = self.expr(a);
                self.g.powi(a, *n)
            }
        }
    }

    /// One kernel per switch of every controller, in spec order: the guard's comparison
    /// operands as roots.
    fn guard_kernels(&mut self) -> Vec<Kernel> {
        let spec = self.spec;
        let mut guards = Vec::new();
        for c in &spec.controllers {
            for s in &c.switches {
                let mut ops = Vec::new();
                self.guard_operands(&s.guard, &mut ops);
                guards.push(Kernel {
                    roots: ops
                        .into_iter()
                        .enumerate()
                        .map(|(k, id)| (Target::GuardOperand(k), id))
                        .collect(),
                });
            }
        }
        guards
    }

    fn guard_operands(&mut self, guard: &Guard, out: &mut Vec<Id>) {
        match guard {
            Guard::Cmp(_, a, b) => {
                let (a, b) = (self.expr(a), self.expr(b));
                out.push(a);
                out.push(b);
            }
            Guard::And(a, b) | Guard::Or(a, b) => {
                self.guard_operands(a, out);
                self.guard_operands(b, out);
            }
            Guard::Not(a) => self.guard_operands(a, out),
        }
    }
}

/// Jacobian rows: `(row, col, entry)` for every entry that is not a structural zero (all
/// entries when `keep_zeros`, for the naive count).
fn jacobian(
    g: &mut ExprGraph,
    d: &mut Differentiator,
    rows: &[Id],
    vars: &[Var],
    keep_zeros: bool,
) -> Vec<(usize, usize, Id)> {
    let mut out = Vec::new();
    for (i, &r) in rows.iter().enumerate() {
        for (j, &v) in vars.iter().enumerate() {
            let e = d.diff(g, r, v);
            if keep_zeros || !g.is_zero(e) {
                out.push((i, j, e));
            }
        }
    }
    out
}

/// Second derivatives of `rows` in `vars`, upper triangle, from the first-derivative entries
/// `jac` (`(row, col, ∂row/∂var_col)`, structural zeros already left out): each entry is
/// differentiated once more by the same memoising differentiator, so the second derivatives
/// share the value and first-derivative nodes. `(row, a, b, entry)` with `a <= b`, for the
/// entries that are not structurally zero.
fn hessian(
    g: &mut ExprGraph,
    d: &mut Differentiator,
    jac: &[(usize, usize, Id)],
    vars: &[Var],
) -> Vec<(usize, usize, usize, Id)> {
    let mut out = Vec::new();
    for &(i, a, e) in jac {
        for (b, &v) in vars.iter().enumerate().skip(a) {
            let e2 = d.diff(g, e, v);
            if !g.is_zero(e2) {
                out.push((i, a, b, e2));
            }
        }
    }
    out
}

/// Lowers `spec` and builds every kernel. `simplify = false` gives the naive baseline
/// (raw graph, unpruned derivatives, all Jacobian entries kept) used only for counting.
pub fn lower(spec: &ModelSpec, simplify: bool) -> Lowered {
    let mut l = Lowerer {
        spec,
        // The constants' values let exact zeros among constant subexpressions become
        // structural (`graph` module docs); the naive baseline keeps everything.
        g: if simplify {
            ExprGraph::with_consts(spec.consts.iter().map(|c| c.value).collect())
        } else {
            ExprGraph::raw()
        },
        lets: vec![None; spec.lets.len()],
        outputs: vec![None; spec.outputs.len()],
        names: BTreeMap::new(),
    };
    let f: Vec<Id> = spec.states.iter().map(|s| l.expr(&s.der)).collect();
    let y: Vec<Id> = (0..spec.outputs.len()).map(|i| l.output_id(i)).collect();
    let h: Vec<Id> = spec.constraints.iter().map(|c| l.expr(&c.expr)).collect();
    let guards = l.guard_kernels();
    let est = spec.estimation.as_ref();
    let z: Vec<Id> = est.map_or_else(Vec::new, |e| {
        e.measurements.iter().map(|m| l.expr(&m.expr)).collect()
    });
    let sz: Vec<Id> = est.map_or_else(Vec::new, |e| {
        e.measurements.iter().map(|m| l.expr(&m.noise)).collect()
    });
    let sq: Vec<Id> = est.map_or_else(Vec::new, |e| {
        e.process_noise.iter().map(|q| l.expr(q)).collect()
    });
    let xs: Vec<Var> = (0..spec.states.len()).map(Var::State).collect();
    let us: Vec<Var> = (0..spec.inputs.len()).map(Var::Input).collect();
    let mut d = if simplify {
        Differentiator::new()
    } else {
        Differentiator::naive()
    };
    let keep = !simplify;
    let mut g = l.g;
    let jx = jacobian(&mut g, &mut d, &f, &xs, keep);
    let ju = jacobian(&mut g, &mut d, &f, &us, keep);
    let jy = jacobian(&mut g, &mut d, &y, &xs, keep);
    let jh = jacobian(&mut g, &mut d, &h, &xs, keep);
    let jz = jacobian(&mut g, &mut d, &z, &xs, keep);
    // Hessians in `z = (x, u)` (states then inputs): the Jacobian entries in that order.
    // Only for the emitted model: the naive baseline counts first-derivative kernels only.
    let (fzz, yxx, hxx) = if simplify {
        let zs: Vec<Var> = xs.iter().chain(&us).copied().collect();
        let jz = jacobian(&mut g, &mut d, &f, &zs, false);
        let jy_nz = jacobian(&mut g, &mut d, &y, &xs, false);
        let jh_nz = jacobian(&mut g, &mut d, &h, &xs, false);
        (
            hessian(&mut g, &mut d, &jz, &zs),
            hessian(&mut g, &mut d, &jy_nz, &xs),
            hessian(&mut g, &mut d, &jh_nz, &xs),
        )
    } else {
        (Vec::new(), Vec::new(), Vec::new())
    };

    // dy_i/dt = Σ_j ∂y_i/∂x_j f_j, over the structural non-zeros of ∂y/∂x.
    let mut ydot = Vec::new();
    for i in 0..y.len() {
        let mut acc = g.num(0.0);
        for &(_, j, e) in jy.iter().filter(|(r, _, _)| *r == i) {
            let t = g.mul(e, f[j]);
            acc = g.add(acc, t);
        }
        ydot.push(acc);
    }

    let values = |t: fn(usize) -> Target, v: &[Id]| -> Vec<(Target, Id)> {
        v.iter().enumerate().map(|(i, &id)| (t(i), id)).collect()
    };
    let entries = |t: fn(usize, usize) -> Target, v: &[(usize, usize, Id)]| -> Vec<(Target, Id)> {
        v.iter().map(|&(i, j, id)| (t(i, j), id)).collect()
    };
    let dynamics = Kernel {
        roots: values(Target::Xdot, &f),
    };
    let mut dj = dynamics.roots.clone();
    dj.extend(entries(Target::Jx, &jx));
    dj.extend(entries(Target::Ju, &ju));
    let outputs = Kernel {
        roots: values(Target::Y, &y),
    };
    let mut oj = outputs.roots.clone();
    oj.extend(entries(Target::Jy, &jy));
    let cost_kernels = cost_kernels(spec, &oj);
    let constraints = Kernel {
        roots: values(Target::H, &h),
    };
    let mut cj = constraints.roots.clone();
    cj.extend(entries(Target::Jh, &jh));
    let measurements = Kernel {
        roots: values(Target::Z, &z),
    };
    let mut zj = measurements.roots.clone();
    zj.extend(entries(Target::Jz, &jz));
    Lowered {
        graph: g,
        names: l.names,
        dynamics,
        dynamics_jacobian: Kernel { roots: dj },
        outputs,
        outputs_jacobian: Kernel { roots: oj },
        cost_outputs_jacobian: cost_kernels,
        constraints,
        constraints_jacobian: Kernel { roots: cj },
        output_rates: Kernel {
            roots: values(Target::Ydot, &ydot),
        },
        guards,
        dynamics_hessian: Kernel {
            roots: fzz
                .iter()
                .map(|&(i, a, b, id)| (Target::Fzz(i, a, b), id))
                .collect(),
        },
        outputs_hessian: Kernel {
            roots: yxx
                .iter()
                .map(|&(i, a, b, id)| (Target::Yxx(i, a, b), id))
                .collect(),
        },
        constraints_hessian: Kernel {
            roots: hxx
                .iter()
                .map(|&(i, a, b, id)| (Target::Hxx(i, a, b), id))
                .collect(),
        },
        measurements,
        measurements_jacobian: Kernel { roots: zj },
        measurement_noise: Kernel {
            roots: values(Target::Sz, &sz),
        },
        process_noise: Kernel {
            roots: values(Target::Sq, &sq),
        },
    }
}

/// The kernels of `Model::cost_outputs_jacobian`: for each distinct set of outputs a mode
/// weighs (stage or terminal) that is not all of them, the entries of `oj` (the
/// `outputs_jacobian` roots) of those outputs, with the modes that use it.
fn cost_kernels(spec: &ModelSpec, oj: &[(Target, Id)]) -> Vec<CostKernel> {
    let mut kernels: Vec<CostKernel> = Vec::new();
    for (mi, m) in spec.modes.iter().enumerate() {
        let mut set: Vec<usize> = m
            .output_weights
            .iter()
            .chain(&m.terminal_weights)
            .map(|(i, _)| *i)
            .collect();
        set.sort_unstable();
        set.dedup();
        if set.len() == spec.outputs.len() {
            continue;
        }
        if let Some(k) = kernels.iter_mut().find(|k| k.outputs == set) {
            k.modes.push(mi);
            continue;
        }
        let roots = oj
            .iter()
            .filter(|(t, _)| match t {
                Target::Y(i) | Target::Jy(i, _) => set.contains(i),
                _ => false,
            })
            .copied()
            .collect();
        kernels.push(CostKernel {
            modes: vec![mi],
            outputs: set,
            kernel: Kernel { roots },
        });
    }
    kernels
}

/// Whether a constant's spec expression can be written as a Rust `const` initialiser
/// (arithmetic, negation, small `powi`, other constants) rather than its folded value.
pub fn const_expr_is_const_evaluable(e: &Expr) -> bool {
    match e {
        Expr::Num(_) | Expr::Const(_) => true,
        Expr::Unary(_, a) => const_expr_is_const_evaluable(a),
        Expr::Binary(_, a, b) => {
            const_expr_is_const_evaluable(a) && const_expr_is_const_evaluable(b)
        }
        Expr::Powi(a, n) => (1..=4).contains(n) && const_expr_is_const_evaluable(a),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A two-state spec whose `der v` has the fish's structure `(M_y − M_x)/Λ · u·v`, and a
    /// parameter whose default is zero (parameters are runtime values: never folded).
    fn spec(m_y: &str) -> ModelSpec {
        let src = format!(
            "model zero_fold;\n\
             const M_x = 3.0;\n\
             const M_y = {m_y};\n\
             const Lz = 0.02;\n\
             param k = 0.0;\n\
             state u;\n\
             state v;\n\
             input w in -1.0..=1.0;\n\
             der u = w - k * u;\n\
             der v = (M_y - M_x) / Lz * u * v - v + w;\n\
             output y = u;\n\
             horizon {{ N = 3, dt = 0.1, Tc = 1, integrator = rk4, substeps = 1 }}\n\
             mode only {{ outputs {{ y: 1.0 }} inputs {{ w: 0.1 }} }}\n\
             controller c {{ modes only; }}\n"
        );
        tsov_model_spec::parse_str(&src, "zero_fold.nmpc").unwrap_or_else(|e| panic!("{e}"))
    }

    fn jx(l: &Lowered) -> Vec<(usize, usize)> {
        l.dynamics_jacobian
            .roots
            .iter()
            .filter_map(|(t, _)| match *t {
                Target::Jx(i, j) => Some((i, j)),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn an_exactly_zero_constant_difference_removes_its_products() {
        let l = lower(&spec("1.0 + 2.0"), true);
        // ∂v̇/∂u = 0·v and ∂v̇/∂v = 0·u − 1: only the `−1` remains; ∂u̇/∂u = −k stays
        // although k's default is 0.
        assert_eq!(jx(&l), vec![(0, 0), (1, 1)]);
        let (_, dvv) = l.dynamics_jacobian.roots[..]
            .iter()
            .find(|(t, _)| *t == Target::Jx(1, 1))
            .copied()
            .unwrap();
        assert_eq!(l.graph.num_value(dvv), Some(-1.0));
        // ∂²v̇/∂u∂v would be that zero constant itself: not in the Hessian either.
        assert!(
            l.dynamics_hessian
                .roots
                .iter()
                .all(|(t, _)| !matches!(t, Target::Fzz(1, ..)))
        );
    }

    #[test]
    fn a_nonzero_constant_difference_stays_symbolic() {
        let l = lower(&spec("2.5"), true);
        assert_eq!(jx(&l), vec![(0, 0), (1, 0), (1, 1)]);
        let (_, dvu) = l.dynamics_jacobian.roots[..]
            .iter()
            .find(|(t, _)| *t == Target::Jx(1, 0))
            .copied()
            .unwrap();
        // (M_y − M_x)/Lz · v: the quotient is a node over the named constants, not −25.0.
        let Node::Mul(q, _) = l.graph.node(dvu) else {
            panic!("{:?}", l.graph.node(dvu))
        };
        assert!(matches!(l.graph.node(q), Node::Div(..)));
        let Node::Div(diff, _) = l.graph.node(q) else {
            unreachable!()
        };
        assert!(matches!(
            l.graph.node(diff),
            Node::Sub(a, b) if l.graph.node(a) == Node::Var(Var::Const(1))
                && l.graph.node(b) == Node::Var(Var::Const(0))
        ));
        assert_eq!(l.graph.constant(q), Some((2.5 - 3.0) / 0.02));
    }
}
