//! Validation: spanned AST → [`ModelSpec`], resolving every name and establishing the
//! invariants documented in [`crate::spec`]. Every failure is a [`SpecError`] at the
//! position of the offending token; the checks run in a fixed order so the first error
//! reported for a file is deterministic.

use std::collections::HashMap;

use crate::error::{SpecError, suggestion};
use crate::eval::{Real, apply};
use crate::parse::{AExpr, AGuard, AstFile, Item, Name};
use crate::spec::{
    BinOp, CmpOp, Const, Constraint, ControllerSpec, Expr, Func, Guard, Horizon, Input,
    InputConstraint, IntegratorKind, Let, Mode, ModelSpec, Output, Param, Pos, State, Switch, UnOp,
    Weight,
};

/// What a value name denotes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Const,
    Param,
    State,
    Input,
    Let,
    Output,
}

impl Kind {
    /// With its article: "a constant", "an input".
    fn a(self) -> &'static str {
        match self {
            Kind::Const => "a constant",
            Kind::Param => "a param",
            Kind::State => "a state",
            Kind::Input => "an input",
            Kind::Let => "a let",
            Kind::Output => "an output",
        }
    }

    fn word(self) -> &'static str {
        match self {
            Kind::Const => "constant",
            Kind::Param => "param",
            Kind::State => "state",
            Kind::Input => "input",
            Kind::Let => "let",
            Kind::Output => "output",
        }
    }
}

/// Where an expression appears, which decides the names it may use.
#[derive(Clone, Copy)]
enum Scope<'a> {
    /// The definition of constant `i`: numbers and constants `< i`.
    ConstDef(usize, &'a str),
    /// Any other constant expression (bounds, defaults, weights, horizon): numbers and
    /// constants; the text names it (e.g. "the default of param `eta`").
    ConstExpr(&'a str),
    /// The definition of let `j`: consts, params, states, inputs, lets `< j`.
    LetDef(usize, &'a str),
    /// `der NAME`: consts, params, states, inputs, lets.
    Der(&'a str),
    /// An output, constraint or guard: everything but inputs (also through lets).
    NoInput(&'a str),
}

struct Validator<'s> {
    file: &'s str,
    src: &'s str,
    names: HashMap<String, (Kind, usize, Pos)>,
    /// Declaration order of value names, for deterministic suggestions.
    order: Vec<String>,
    consts: Vec<Const>,
    /// For each let: the input it uses (directly or through other lets), with the let chain.
    let_input: Vec<Option<(String, String)>>,
    lets_pos: Vec<Pos>,
}

type Res<T> = Result<T, SpecError>;

/// A validated `constraint` item: a path constraint on states and params, or a linear
/// constraint on the inputs.
enum Checked {
    Path(Constraint),
    Input(InputConstraint),
}

/// Validates a parsed file.
pub fn validate(ast: &AstFile, file: &str, src: &str) -> Res<ModelSpec> {
    let mut v = Validator {
        file,
        src,
        names: HashMap::new(),
        order: Vec::new(),
        consts: Vec::new(),
        let_input: Vec::new(),
        lets_pos: Vec::new(),
    };
    v.run(ast)
}

fn is_finite_nonneg(v: f64) -> bool {
    v.is_finite() && v >= 0.0
}

impl<'s> Validator<'s> {
    fn err(&self, pos: Pos, msg: impl Into<String>) -> SpecError {
        SpecError::at(self.file, self.src, pos, msg)
    }

    fn declare(&mut self, n: &Name, kind: Kind, index: usize) -> Res<()> {
        if let Some((k, _, p)) = self.names.get(&n.s) {
            return Err(self.err(
                n.pos,
                format!(
                    "duplicate name `{}`: already declared as {} at {}:{}",
                    n.s,
                    k.a(),
                    p.line,
                    p.column
                ),
            ));
        }
        self.names.insert(n.s.clone(), (kind, index, n.pos));
        self.order.push(n.s.clone());
        Ok(())
    }

    fn unknown_name(&self, n: &Name) -> SpecError {
        self.err(
            n.pos,
            format!(
                "unknown name `{}`{}",
                n.s,
                suggestion(&n.s, self.order.iter().map(String::as_str))
            ),
        )
    }

    fn run(&mut self, ast: &AstFile) -> Res<ModelSpec> {
        // 1. The model line.
        let mut model: Option<(&Name, &str)> = None;
        for it in &ast.items {
            if let Item::Model(n) = &it.item {
                if let Some((first, _)) = model {
                    return Err(self.err(
                        n.pos,
                        format!(
                            "duplicate `model` line (first at {}:{})",
                            first.pos.line, first.pos.column
                        ),
                    ));
                }
                model = Some((n, &it.doc));
            }
        }
        let Some((model_name, model_doc)) = model else {
            return Err(self.err(Pos { line: 1, column: 1 }, "missing `model NAME;` line"));
        };
        let doc = [ast.inner_doc.as_str(), model_doc]
            .iter()
            .filter(|d| !d.is_empty())
            .copied()
            .collect::<Vec<_>>()
            // A blank line between the file's `//!` text and the model's `///` text: they are
            // separate paragraphs (and a list ending the first must not swallow the second).
            .join("\n\n");

        // 2. Declare every value name, in file order.
        let (mut nc, mut np, mut ns, mut ni, mut nl, mut no) = (0, 0, 0, 0, 0, 0);
        for it in &ast.items {
            let (n, kind, counter) = match &it.item {
                Item::Const(n, _) => (n, Kind::Const, &mut nc),
                Item::Param(n, _) => (n, Kind::Param, &mut np),
                Item::State(n) => (n, Kind::State, &mut ns),
                Item::Input(n, _, _) => (n, Kind::Input, &mut ni),
                Item::Let(n, _) => (n, Kind::Let, &mut nl),
                Item::Output(n, _) => (n, Kind::Output, &mut no),
                _ => continue,
            };
            let idx = *counter;
            *counter += 1;
            self.declare(n, kind, idx)?;
        }
        if ns == 0 {
            return Err(self.err(
                model_name.pos,
                format!("model `{}` declares no `state`", model_name.s),
            ));
        }
        if ni == 0 {
            return Err(self.err(
                model_name.pos,
                format!("model `{}` declares no `input`", model_name.s),
            ));
        }

        // 3. Constants, in order.
        for it in &ast.items {
            if let Item::Const(n, e) = &it.item {
                let i = self.consts.len();
                let what = format!("constant `{}`", n.s);
                let expr = self.resolve(e, Scope::ConstDef(i, &what))?;
                let value = self.fold(&expr);
                if !value.is_finite() {
                    return Err(self.err(
                        e.pos(),
                        format!(
                            "constant `{}` is not finite (it evaluates to {value:?})",
                            n.s
                        ),
                    ));
                }
                self.consts.push(Const {
                    name: n.s.clone(),
                    expr,
                    value,
                    doc: it.doc.clone(),
                    pos: n.pos,
                });
            }
        }

        // 4. Params.
        let mut params = Vec::new();
        for it in &ast.items {
            if let Item::Param(n, e) = &it.item {
                let what = format!("the default of param `{}`", n.s);
                let default = self.const_value(e, &what)?;
                params.push(Param {
                    name: n.s.clone(),
                    default,
                    doc: it.doc.clone(),
                    pos: n.pos,
                });
            }
        }

        // 5. Target.
        let mut target = None;
        let mut target_pos: Option<Pos> = None;
        for it in &ast.items {
            if let Item::Target(x, y, pos) = &it.item {
                if let Some(p) = target_pos {
                    return Err(self.err(
                        *pos,
                        format!("duplicate `target` (first at {}:{})", p.line, p.column),
                    ));
                }
                target_pos = Some(*pos);
                let ix = self.param_index(x, "target")?;
                let iy = self.param_index(y, "target")?;
                target = Some((ix, iy));
            }
        }

        // 6. Inputs.
        let mut inputs = Vec::new();
        for it in &ast.items {
            if let Item::Input(n, lo, hi) = &it.item {
                let what = format!("a bound of input `{}`", n.s);
                let l = self.const_value(lo, &what)?;
                let h = self.const_value(hi, &what)?;
                if l > h {
                    return Err(self.err(
                        lo.pos(),
                        format!(
                            "input `{}` has lower bound {l:?} above its upper bound {h:?}",
                            n.s
                        ),
                    ));
                }
                inputs.push(Input {
                    name: n.s.clone(),
                    lo: l,
                    hi: h,
                    doc: it.doc.clone(),
                    pos: n.pos,
                });
            }
        }

        // 7. Lets, in order (a let may use only earlier lets).
        let mut lets = Vec::new();
        for it in &ast.items {
            if let Item::Let(n, e) = &it.item {
                let j = lets.len();
                let what = format!("let `{}`", n.s);
                let expr = self.resolve(e, Scope::LetDef(j, &what))?;
                let uses = self.input_use(&expr);
                self.let_input.push(uses.map(|(input, via)| {
                    let chain = match via {
                        Some(v) => format!("{} -> {v}", n.s),
                        None => n.s.clone(),
                    };
                    (input, chain)
                }));
                self.lets_pos.push(n.pos);
                lets.push(Let {
                    name: n.s.clone(),
                    expr,
                    doc: it.doc.clone(),
                    pos: n.pos,
                });
            }
        }

        // 8. Derivatives.
        let mut ders: Vec<Option<(Expr, Pos)>> = vec![None; ns];
        for it in &ast.items {
            if let Item::Der(n, e) = &it.item {
                let idx = match self.names.get(&n.s) {
                    Some((Kind::State, i, _)) => *i,
                    Some((k, _, _)) => {
                        return Err(self.err(
                            n.pos,
                            format!("`der {}`: `{}` is {}, not a state", n.s, n.s, k.a()),
                        ));
                    }
                    None => {
                        let states = self.of_kind(Kind::State);
                        return Err(self.err(
                            n.pos,
                            format!(
                                "`der` for unknown state `{}`{}",
                                n.s,
                                suggestion(&n.s, states.iter().map(String::as_str))
                            ),
                        ));
                    }
                };
                if let Some((_, first)) = &ders[idx] {
                    return Err(self.err(
                        n.pos,
                        format!(
                            "duplicate `der {}` (first at {}:{})",
                            n.s, first.line, first.column
                        ),
                    ));
                }
                let what = format!("`der {}`", n.s);
                let expr = self.resolve(e, Scope::Der(&what))?;
                ders[idx] = Some((expr, n.pos));
            }
        }
        let mut states = Vec::new();
        let mut si = 0;
        for it in &ast.items {
            if let Item::State(n) = &it.item {
                let Some((der, _)) = ders[si].take() else {
                    return Err(self.err(
                        n.pos,
                        format!(
                            "state `{}` has no derivative: add `der {} = ...;`",
                            n.s, n.s
                        ),
                    ));
                };
                si += 1;
                states.push(State {
                    name: n.s.clone(),
                    der,
                    doc: it.doc.clone(),
                    pos: n.pos,
                });
            }
        }

        // 9. Outputs (may use each other, acyclically).
        let mut outputs = Vec::new();
        for it in &ast.items {
            if let Item::Output(n, e) = &it.item {
                let what = format!("output `{}`", n.s);
                let expr = self.resolve(e, Scope::NoInput(&what))?;
                outputs.push(Output {
                    name: n.s.clone(),
                    expr,
                    doc: it.doc.clone(),
                    pos: n.pos,
                });
            }
        }
        self.check_output_cycles(&outputs)?;

        // 10. Constraints: path constraints on (x, p), and linear input constraints (a
        // constraint whose expression uses inputs), which share one namespace.
        let mut constraints: Vec<Constraint> = Vec::new();
        let mut input_constraints: Vec<InputConstraint> = Vec::new();
        for it in &ast.items {
            if let Item::Constraint {
                name,
                parts,
                ops,
                soft,
            } = &it.item
            {
                let first = constraints
                    .iter()
                    .map(|c| (&c.name, c.pos))
                    .chain(input_constraints.iter().map(|c| (&c.name, c.pos)))
                    .find(|(n, _)| **n == name.s);
                if let Some((_, pos)) = first {
                    return Err(self.err(
                        name.pos,
                        format!(
                            "duplicate constraint `{}` (first at {}:{})",
                            name.s, pos.line, pos.column
                        ),
                    ));
                }
                match self.constraint(name, parts, ops, soft, &it.doc, &lets, &inputs)? {
                    Checked::Path(c) => constraints.push(c),
                    Checked::Input(c) => input_constraints.push(c),
                }
            }
        }

        // 11. Horizon.
        let horizon = self.horizon(ast, model_name.pos)?;

        // 12. Modes.
        let mut modes: Vec<Mode> = Vec::new();
        for it in &ast.items {
            if let Item::Mode(n, sections) = &it.item {
                if let Some(m) = modes.iter().find(|m| m.name == n.s) {
                    return Err(self.err(
                        n.pos,
                        format!(
                            "duplicate mode `{}` (first at {}:{})",
                            n.s, m.pos.line, m.pos.column
                        ),
                    ));
                }
                let m = self.mode(n, sections, &it.doc, &params)?;
                modes.push(m);
            }
        }
        if modes.is_empty() {
            return Err(self.err(
                model_name.pos,
                format!("model `{}` declares no `mode` (the cost)", model_name.s),
            ));
        }

        // 13. Controllers.
        let mut controllers: Vec<ControllerSpec> = Vec::new();
        for it in &ast.items {
            if let Item::Controller {
                name,
                modes: list,
                modes_pos,
                initial,
                switches,
            } = &it.item
            {
                if let Some(c) = controllers.iter().find(|c| c.name == name.s) {
                    return Err(self.err(
                        name.pos,
                        format!(
                            "duplicate controller `{}` (first at {}:{})",
                            name.s, c.pos.line, c.pos.column
                        ),
                    ));
                }
                let c =
                    self.controller(name, list, *modes_pos, initial, switches, &it.doc, &modes)?;
                controllers.push(c);
            }
        }
        if controllers.is_empty() {
            return Err(self.err(
                model_name.pos,
                format!(
                    "model `{}` declares no `controller`; add e.g. `controller main {{ modes {}; }}`",
                    model_name.s, modes[0].name
                ),
            ));
        }

        Ok(ModelSpec {
            name: model_name.s.clone(),
            doc,
            consts: std::mem::take(&mut self.consts),
            params,
            states,
            inputs,
            lets,
            outputs,
            constraints,
            input_constraints,
            horizon,
            modes,
            controllers,
            target,
        })
    }

    fn of_kind(&self, kind: Kind) -> Vec<String> {
        self.order
            .iter()
            .filter(|s| self.names.get(*s).is_some_and(|(k, _, _)| *k == kind))
            .cloned()
            .collect()
    }

    fn param_index(&self, n: &Name, ctx: &str) -> Res<usize> {
        match self.names.get(&n.s) {
            Some((Kind::Param, i, _)) => Ok(*i),
            Some((k, _, _)) => {
                Err(self.err(n.pos, format!("{ctx} `{}` is {}, not a param", n.s, k.a())))
            }
            None => {
                let ps = self.of_kind(Kind::Param);
                Err(self.err(
                    n.pos,
                    format!(
                        "{ctx} names unknown param `{}`{}",
                        n.s,
                        suggestion(&n.s, ps.iter().map(String::as_str))
                    ),
                ))
            }
        }
    }

    /// Resolves and folds a constant expression.
    fn const_value(&self, e: &AExpr, what: &str) -> Res<f64> {
        let r = self.resolve(e, Scope::ConstExpr(what))?;
        let v = self.fold(&r);
        if !v.is_finite() {
            return Err(self.err(
                e.pos(),
                format!("{what} is not finite (it evaluates to {v:?})"),
            ));
        }
        Ok(v)
    }

    /// Folds an expression of numbers and constants.
    fn fold(&self, e: &Expr) -> f64 {
        match e {
            Expr::Num(v) => *v,
            Expr::Const(i) => self.consts.get(*i).map_or(f64::NAN, |c| c.value),
            Expr::Unary(UnOp::Neg, a) => -self.fold(a),
            Expr::Binary(op, a, b) => {
                let (a, b) = (self.fold(a), self.fold(b));
                match op {
                    BinOp::Add => a + b,
                    BinOp::Sub => a - b,
                    BinOp::Mul => a * b,
                    BinOp::Div => a / b,
                }
            }
            Expr::Powi(a, n) => Real::powi(self.fold(a), *n),
            Expr::Call(f, args) => {
                let vals: Vec<f64> = args.iter().map(|a| self.fold(a)).collect();
                apply(*f, &vals)
            }
            _ => f64::NAN,
        }
    }

    fn resolve(&self, e: &AExpr, scope: Scope) -> Res<Expr> {
        Ok(match e {
            AExpr::Num(v, _, _) => Expr::Num(*v),
            AExpr::Neg(a, _) => Expr::Unary(UnOp::Neg, Box::new(self.resolve(a, scope)?)),
            AExpr::Bin(op, a, b, _) => Expr::Binary(
                *op,
                Box::new(self.resolve(a, scope)?),
                Box::new(self.resolve(b, scope)?),
            ),
            AExpr::Call(f, args) => self.call(f, args, scope)?,
            AExpr::Name(n) => self.name(n, scope)?,
        })
    }

    fn call(&self, f: &Name, args: &[AExpr], scope: Scope) -> Res<Expr> {
        let Some(func) = Func::ALL.iter().copied().find(|g| g.name() == f.s) else {
            return Err(self.err(
                f.pos,
                format!(
                    "unknown function `{}`{}",
                    f.s,
                    suggestion(&f.s, Func::ALL.iter().map(|g| g.name()))
                ),
            ));
        };
        if args.len() != func.arity() {
            let n = func.arity();
            return Err(self.err(
                f.pos,
                format!(
                    "`{}` takes {n} argument{}, found {}",
                    f.s,
                    if n == 1 { "" } else { "s" },
                    args.len()
                ),
            ));
        }
        if func == Func::Powi {
            let n = match &args[1] {
                AExpr::Num(v, true, _) => Some(*v),
                AExpr::Neg(a, _) => match &**a {
                    AExpr::Num(v, true, _) => Some(-*v),
                    _ => None,
                },
                _ => None,
            };
            let n = match n {
                Some(v) if v.abs() <= 64.0 => v as i32,
                Some(_) => {
                    return Err(self.err(
                        args[1].pos(),
                        "the exponent of `powi` must be between -64 and 64",
                    ));
                }
                None => {
                    return Err(self.err(
                        args[1].pos(),
                        "the exponent of `powi` must be an integer literal, e.g. `powi(x, 2)`",
                    ));
                }
            };
            return Ok(Expr::Powi(Box::new(self.resolve(&args[0], scope)?), n));
        }
        let args = args
            .iter()
            .map(|a| self.resolve(a, scope))
            .collect::<Res<Vec<_>>>()?;
        Ok(Expr::Call(func, args))
    }

    fn name(&self, n: &Name, scope: Scope) -> Res<Expr> {
        let Some(&(kind, i, decl)) = self.names.get(&n.s) else {
            return Err(self.unknown_name(n));
        };
        let expr = match kind {
            Kind::Const => Expr::Const(i),
            Kind::Param => Expr::Param(i),
            Kind::State => Expr::State(i),
            Kind::Input => Expr::Input(i),
            Kind::Let => Expr::Let(i),
            Kind::Output => Expr::Output(i),
        };
        let bad = |msg: String| Err(self.err(n.pos, msg));
        match scope {
            Scope::ConstDef(c, what) => match kind {
                Kind::Const if i < c => {}
                Kind::Const if i == c => return bad(format!("{what} refers to itself")),
                Kind::Const => {
                    return bad(format!(
                        "{what} uses `{}` before its definition (line {}); constants may use only earlier constants",
                        n.s, decl.line
                    ));
                }
                k => {
                    return bad(format!(
                        "{what} refers to {} `{}`; constants may use only numbers and earlier constants",
                        k.word(),
                        n.s
                    ));
                }
            },
            Scope::ConstExpr(what) => {
                if kind != Kind::Const {
                    return bad(format!(
                        "{what} must be a constant expression, but `{}` is {}",
                        n.s,
                        kind.a()
                    ));
                }
            }
            Scope::LetDef(j, what) => match kind {
                Kind::Let if i == j => return bad(format!("{what} refers to itself")),
                Kind::Let if i > j => {
                    return bad(format!(
                        "{what} uses `{}` before its definition (line {}); a let may use only earlier lets",
                        n.s, decl.line
                    ));
                }
                Kind::Output => {
                    return bad(format!(
                        "{what} uses output `{}`; lets cannot use outputs",
                        n.s
                    ));
                }
                _ => {}
            },
            Scope::Der(what) => {
                if kind == Kind::Output {
                    return bad(format!(
                        "{what} uses output `{}`; derivatives cannot use outputs (use a `let`)",
                        n.s
                    ));
                }
            }
            Scope::NoInput(what) => {
                if kind == Kind::Input {
                    return bad(format!(
                        "{what} uses input `{}`; outputs, constraints and guards must be functions of states and params only",
                        n.s
                    ));
                }
                if kind == Kind::Let
                    && let Some(Some((input, chain))) = self.let_input.get(i)
                {
                    return bad(format!(
                        "{what} uses input `{input}` through let {}; outputs, constraints and guards must be functions of states and params only",
                        chain
                            .split(" -> ")
                            .map(|s| format!("`{s}`"))
                            .collect::<Vec<_>>()
                            .join(" -> ")
                    ));
                }
            }
        }
        Ok(expr)
    }

    /// The first input an expression uses, directly (`via = None`) or through a let chain.
    fn input_use(&self, e: &Expr) -> Option<(String, Option<String>)> {
        match e {
            Expr::Input(i) => Some((self.name_of(Kind::Input, *i), None)),
            Expr::Let(i) => self
                .let_input
                .get(*i)
                .cloned()
                .flatten()
                .map(|(inp, chain)| (inp, Some(chain))),
            Expr::Unary(_, a) | Expr::Powi(a, _) => self.input_use(a),
            Expr::Binary(_, a, b) => self.input_use(a).or_else(|| self.input_use(b)),
            Expr::Call(_, args) => args.iter().find_map(|a| self.input_use(a)),
            _ => None,
        }
    }

    fn name_of(&self, kind: Kind, i: usize) -> String {
        self.of_kind(kind).get(i).cloned().unwrap_or_default()
    }

    fn check_output_cycles(&self, outputs: &[Output]) -> Res<()> {
        fn deps(e: &Expr, out: &mut Vec<usize>) {
            match e {
                Expr::Output(i) if !out.contains(i) => out.push(*i),
                Expr::Unary(_, a) | Expr::Powi(a, _) => deps(a, out),
                Expr::Binary(_, a, b) => {
                    deps(a, out);
                    deps(b, out);
                }
                Expr::Call(_, args) => args.iter().for_each(|a| deps(a, out)),
                _ => {}
            }
        }
        let graph: Vec<Vec<usize>> = outputs
            .iter()
            .map(|o| {
                let mut d = Vec::new();
                deps(&o.expr, &mut d);
                d
            })
            .collect();
        // 0 = unvisited, 1 = on the stack, 2 = done.
        let mut color = vec![0u8; outputs.len()];
        for start in 0..outputs.len() {
            if color[start] != 0 {
                continue;
            }
            // Iterative DFS with an explicit path.
            let mut path: Vec<(usize, usize)> = vec![(start, 0)];
            color[start] = 1;
            while let Some(&mut (node, ref mut next)) = path.last_mut() {
                if let Some(&child) = graph[node].get(*next) {
                    *next += 1;
                    match color[child] {
                        0 => {
                            color[child] = 1;
                            path.push((child, 0));
                        }
                        1 => {
                            let from = path.iter().position(|(n, _)| *n == child).unwrap_or(0);
                            let mut names: Vec<&str> = path[from..]
                                .iter()
                                .map(|(n, _)| outputs[*n].name.as_str())
                                .collect();
                            names.push(outputs[child].name.as_str());
                            return Err(self.err(
                                outputs[child].pos,
                                format!(
                                    "output `{}` depends on itself: {}",
                                    outputs[child].name,
                                    names.join(" -> ")
                                ),
                            ));
                        }
                        _ => {}
                    }
                } else {
                    color[node] = 2;
                    path.pop();
                }
            }
        }
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn constraint(
        &self,
        name: &Name,
        parts: &[AExpr],
        ops: &[(CmpOp, Pos)],
        soft: &Option<(AExpr, AExpr)>,
        doc: &str,
        lets: &[Let],
        inputs: &[Input],
    ) -> Res<Checked> {
        for (op, pos) in ops {
            if matches!(op, CmpOp::Lt | CmpOp::Gt) {
                return Err(self.err(
                    *pos,
                    format!(
                        "constraint `{}`: use `<=` or `>=` (strict comparisons are not supported)",
                        name.s
                    ),
                ));
            }
        }
        let what = format!("constraint `{}`", name.s);
        let bound_what = format!("a bound of constraint `{}`", name.s);
        let is_const = |e: &AExpr| self.resolve(e, Scope::ConstExpr("")).is_ok();
        let (expr_a, lo, hi) = match (parts, ops) {
            ([a, b], [(op, _)]) => {
                // One side is the bound; prefer the right.
                let (e, bound, op) = if is_const(b) || !is_const(a) {
                    (a, b, *op)
                } else {
                    (
                        b,
                        a,
                        if *op == CmpOp::Le {
                            CmpOp::Ge
                        } else {
                            CmpOp::Le
                        },
                    )
                };
                let v = self.const_value(bound, &bound_what)?;
                if op == CmpOp::Ge {
                    (e, v, f64::INFINITY)
                } else {
                    (e, f64::NEG_INFINITY, v)
                }
            }
            ([a, e, b], [(o1, p1), (o2, _)]) => {
                if o1 != o2 {
                    return Err(self.err(
                        *p1,
                        format!(
                            "constraint `{}`: a two-sided constraint reads `lo <= expr <= hi` or `hi >= expr >= lo`",
                            name.s
                        ),
                    ));
                }
                let va = self.const_value(a, &bound_what)?;
                let vb = self.const_value(b, &bound_what)?;
                if *o1 == CmpOp::Le {
                    (e, va, vb)
                } else {
                    (e, vb, va)
                }
            }
            _ => {
                return Err(self.err(name.pos, format!("malformed constraint `{}`", name.s)));
            }
        };
        if lo > hi {
            return Err(self.err(
                expr_a.pos(),
                format!(
                    "constraint `{}` has lower bound {lo:?} above its upper bound {hi:?}",
                    name.s
                ),
            ));
        }
        if self.mentions_input(expr_a) {
            return self
                .input_constraint(name, expr_a, lo, hi, soft, doc, lets, inputs)
                .map(Checked::Input);
        }
        let expr = self.resolve(expr_a, Scope::NoInput(&what))?;
        let soft = match soft {
            None => None,
            Some((l1, l2)) => {
                let pw = format!("the penalty of constraint `{}`", name.s);
                let a = self.const_value(l1, &pw)?;
                let b = self.const_value(l2, &pw)?;
                for (v, e) in [(a, l1), (b, l2)] {
                    if !is_finite_nonneg(v) {
                        return Err(
                            self.err(e.pos(), format!("{pw} must be non-negative, found {v:?}"))
                        );
                    }
                }
                Some((a, b))
            }
        };
        Ok(Checked::Path(Constraint {
            name: name.s.clone(),
            expr,
            lo,
            hi,
            soft,
            doc: doc.to_string(),
            pos: name.pos,
        }))
    }

    /// Whether an expression uses an input, directly or through a let (before resolution, so
    /// that the constraint is classified before its names are checked against a scope).
    fn mentions_input(&self, e: &AExpr) -> bool {
        match e {
            AExpr::Num(..) => false,
            AExpr::Name(n) => match self.names.get(&n.s) {
                Some((Kind::Input, _, _)) => true,
                Some((Kind::Let, i, _)) => matches!(self.let_input.get(*i), Some(Some(_))),
                _ => false,
            },
            AExpr::Neg(a, _) => self.mentions_input(a),
            AExpr::Bin(_, a, b, _) => self.mentions_input(a) || self.mentions_input(b),
            AExpr::Call(_, args) => args.iter().any(|a| self.mentions_input(a)),
        }
    }

    /// A constraint whose expression uses inputs: it must be hard and linear in the inputs
    /// with constant coefficients (`lo <= a · u + c <= hi`), because the solvers enforce it as
    /// a constant row of the QP on every free move; and the safe input must satisfy it,
    /// because the controller falls back to the safe input.
    #[allow(clippy::too_many_arguments)]
    fn input_constraint(
        &self,
        name: &Name,
        e: &AExpr,
        lo: f64,
        hi: f64,
        soft: &Option<(AExpr, AExpr)>,
        doc: &str,
        lets: &[Let],
        inputs: &[Input],
    ) -> Res<InputConstraint> {
        let what = format!("input constraint `{}`", name.s);
        if let Some((l1, _)) = soft {
            return Err(self.err(
                l1.pos(),
                format!(
                    "{what} cannot be soft: a constraint on inputs is enforced exactly on every move (remove `soft(...)`)"
                ),
            ));
        }
        let (coeffs, offset) = self.linear_form(e, lets, inputs.len(), &what)?;
        if coeffs.iter().all(|a| *a == 0.0) {
            return Err(self.err(
                e.pos(),
                format!("{what}: its inputs cancel (every coefficient is 0)"),
            ));
        }
        if let Some(a) = coeffs.iter().chain([&offset]).find(|a| !a.is_finite()) {
            return Err(self.err(
                e.pos(),
                format!("{what} has a non-finite coefficient {a:?}"),
            ));
        }
        let (lo, hi) = (lo - offset, hi - offset);
        // The safe input (the point of the box nearest zero) is what the controller returns
        // when it has nothing better, so it must be feasible; this also proves the feasible
        // set of the inputs non-empty.
        let safe: Vec<f64> = inputs.iter().map(|i| 0.0f64.max(i.lo).min(i.hi)).collect();
        let value: f64 = coeffs.iter().zip(&safe).map(|(a, u)| a * u).sum();
        if !(lo <= value && value <= hi) {
            return Err(self.err(
                name.pos,
                format!(
                    "{what} excludes the safe input {safe:?} (the point of the input box nearest zero, which the controller falls back to): {value:?} is outside [{lo:?}, {hi:?}]"
                ),
            ));
        }
        Ok(InputConstraint {
            name: name.s.clone(),
            coeffs,
            lo,
            hi,
            doc: doc.to_string(),
            pos: name.pos,
        })
    }

    /// `(a, c)` with `e = a · u + c`, or an error at the first part of `e` that is not linear
    /// in the inputs with constant coefficients.
    fn linear_form(&self, e: &AExpr, lets: &[Let], nu: usize, what: &str) -> Res<(Vec<f64>, f64)> {
        let zero = || vec![0.0; nu];
        if !self.mentions_input(e) {
            return self.input_free_value(e, lets, what).map(|v| (zero(), v));
        }
        let nonlinear = |pos: Pos, why: &str| {
            Err(self.err(
                pos,
                format!(
                    "{what} is not linear in the inputs: {why}; a constraint on inputs must read `lo <= a1 * u1 + a2 * u2 + ... <= hi` with constant coefficients"
                ),
            ))
        };
        match e {
            AExpr::Name(n) => match self.names.get(&n.s) {
                Some(&(Kind::Input, i, _)) => {
                    let mut a = zero();
                    if let Some(v) = a.get_mut(i) {
                        *v = 1.0;
                    }
                    Ok((a, 0.0))
                }
                Some(&(Kind::Let, i, _)) => {
                    let Some(l) = lets.get(i) else {
                        return Err(self.err(n.pos, format!("{what}: unknown let `{}`", n.s)));
                    };
                    match self.linear_expr(&l.expr, lets, nu) {
                        Some(form) => Ok(form),
                        None => match self.first_variable_in(&l.expr, lets) {
                            Some((kind, var)) => Err(self.err(
                                n.pos,
                                format!(
                                    "{what} uses {} `{var}` through let `{}`; a constraint on inputs may use only inputs and constants (constraints mixing inputs with states or params are not supported)",
                                    kind.word(),
                                    n.s
                                ),
                            )),
                            None => nonlinear(
                                n.pos,
                                &format!("let `{}` is not an affine function of the inputs", n.s),
                            ),
                        },
                    }
                }
                _ => Err(self.unknown_name(n)),
            },
            AExpr::Neg(a, _) => {
                let (a, c) = self.linear_form(a, lets, nu, what)?;
                Ok((a.iter().map(|v| -v).collect(), -c))
            }
            AExpr::Bin(op, l, r, pos) => {
                let (la, lc) = self.linear_form(l, lets, nu, what)?;
                let (ra, rc) = self.linear_form(r, lets, nu, what)?;
                let l_const = !self.mentions_input(l);
                let r_const = !self.mentions_input(r);
                match op {
                    BinOp::Add => Ok((la.iter().zip(&ra).map(|(a, b)| a + b).collect(), lc + rc)),
                    BinOp::Sub => Ok((la.iter().zip(&ra).map(|(a, b)| a - b).collect(), lc - rc)),
                    BinOp::Mul if l_const => Ok((ra.iter().map(|a| lc * a).collect(), lc * rc)),
                    BinOp::Mul if r_const => Ok((la.iter().map(|a| a * rc).collect(), lc * rc)),
                    BinOp::Mul => nonlinear(*pos, "a product of two expressions of the inputs"),
                    BinOp::Div if r_const && rc != 0.0 => {
                        Ok((la.iter().map(|a| a / rc).collect(), lc / rc))
                    }
                    BinOp::Div if r_const => Err(self.err(*pos, format!("{what} divides by zero"))),
                    BinOp::Div => nonlinear(*pos, "a division by an expression of the inputs"),
                }
            }
            AExpr::Call(f, _) => nonlinear(f.pos, &format!("`{}` of an input", f.s)),
            AExpr::Num(..) => self.input_free_value(e, lets, what).map(|v| (zero(), v)),
        }
    }

    /// The value of an input-free part of an input constraint: it must be constant.
    fn input_free_value(&self, e: &AExpr, lets: &[Let], what: &str) -> Res<f64> {
        // Find the first name that is not a constant (or a let of constants).
        fn first_variable<'a>(
            v: &Validator,
            e: &'a AExpr,
            lets: &[Let],
        ) -> Option<(&'a Name, Kind)> {
            match e {
                AExpr::Num(..) => None,
                AExpr::Name(n) => match v.names.get(&n.s) {
                    Some(&(Kind::Const, _, _)) => None,
                    Some(&(Kind::Let, i, _))
                        if lets
                            .get(i)
                            .is_some_and(|l| v.fold_with_lets(&l.expr, lets).is_some()) =>
                    {
                        None
                    }
                    Some(&(k, _, _)) => Some((n, k)),
                    None => None,
                },
                AExpr::Neg(a, _) => first_variable(v, a, lets),
                AExpr::Bin(_, a, b, _) => {
                    first_variable(v, a, lets).or_else(|| first_variable(v, b, lets))
                }
                AExpr::Call(_, args) => args.iter().find_map(|a| first_variable(v, a, lets)),
            }
        }
        if let Some((n, k)) = first_variable(self, e, lets) {
            return Err(self.err(
                n.pos,
                format!(
                    "{what} uses {} `{}`; a constraint on inputs may use only inputs and constants (constraints mixing inputs with states or params are not supported)",
                    k.word(),
                    n.s
                ),
            ));
        }
        let r = self.resolve(e, Scope::Der(what))?;
        match self.fold_with_lets(&r, lets) {
            Some(v) if v.is_finite() => Ok(v),
            _ => Err(self.err(e.pos(), format!("{what}: this part is not finite"))),
        }
    }

    /// Folds an expression of numbers, constants and lets of those; `None` if it uses
    /// anything else.
    fn fold_with_lets(&self, e: &Expr, lets: &[Let]) -> Option<f64> {
        Some(match e {
            Expr::Num(v) => *v,
            Expr::Const(i) => self.consts.get(*i)?.value,
            Expr::Let(i) => self.fold_with_lets(&lets.get(*i)?.expr, lets)?,
            Expr::Unary(UnOp::Neg, a) => -self.fold_with_lets(a, lets)?,
            Expr::Binary(op, a, b) => {
                let (a, b) = (self.fold_with_lets(a, lets)?, self.fold_with_lets(b, lets)?);
                match op {
                    BinOp::Add => a + b,
                    BinOp::Sub => a - b,
                    BinOp::Mul => a * b,
                    BinOp::Div => a / b,
                }
            }
            Expr::Powi(a, n) => Real::powi(self.fold_with_lets(a, lets)?, *n),
            Expr::Call(f, args) => {
                let vals = args
                    .iter()
                    .map(|a| self.fold_with_lets(a, lets))
                    .collect::<Option<Vec<f64>>>()?;
                apply(*f, &vals)
            }
            Expr::Param(_) | Expr::State(_) | Expr::Input(_) | Expr::Output(_) => return None,
        })
    }

    /// The first state or param a resolved expression uses (through lets too), for messages.
    fn first_variable_in(&self, e: &Expr, lets: &[Let]) -> Option<(Kind, String)> {
        match e {
            Expr::State(i) => Some((Kind::State, self.name_of(Kind::State, *i))),
            Expr::Param(i) => Some((Kind::Param, self.name_of(Kind::Param, *i))),
            Expr::Let(i) => self.first_variable_in(&lets.get(*i)?.expr, lets),
            Expr::Unary(_, a) | Expr::Powi(a, _) => self.first_variable_in(a, lets),
            Expr::Binary(_, a, b) => self
                .first_variable_in(a, lets)
                .or_else(|| self.first_variable_in(b, lets)),
            Expr::Call(_, args) => args.iter().find_map(|a| self.first_variable_in(a, lets)),
            _ => None,
        }
    }

    /// `(a, c)` with `e = a · u + c` for a resolved (let) expression, `None` if `e` is not
    /// affine in the inputs with constant coefficients.
    fn linear_expr(&self, e: &Expr, lets: &[Let], nu: usize) -> Option<(Vec<f64>, f64)> {
        if let Some(v) = self.fold_with_lets(e, lets) {
            return Some((vec![0.0; nu], v));
        }
        match e {
            Expr::Input(i) => {
                let mut a = vec![0.0; nu];
                *a.get_mut(*i)? = 1.0;
                Some((a, 0.0))
            }
            Expr::Let(i) => self.linear_expr(&lets.get(*i)?.expr, lets, nu),
            Expr::Unary(UnOp::Neg, a) => {
                let (a, c) = self.linear_expr(a, lets, nu)?;
                Some((a.iter().map(|v| -v).collect(), -c))
            }
            Expr::Binary(op, l, r) => {
                let lf = self.fold_with_lets(l, lets);
                let rf = self.fold_with_lets(r, lets);
                match op {
                    BinOp::Add | BinOp::Sub => {
                        let (la, lc) = self.linear_expr(l, lets, nu)?;
                        let (ra, rc) = self.linear_expr(r, lets, nu)?;
                        let s = if *op == BinOp::Add { 1.0 } else { -1.0 };
                        Some((
                            la.iter().zip(&ra).map(|(a, b)| a + s * b).collect(),
                            lc + s * rc,
                        ))
                    }
                    BinOp::Mul => match (lf, rf) {
                        (Some(k), _) => {
                            let (a, c) = self.linear_expr(r, lets, nu)?;
                            Some((a.iter().map(|v| k * v).collect(), k * c))
                        }
                        (_, Some(k)) => {
                            let (a, c) = self.linear_expr(l, lets, nu)?;
                            Some((a.iter().map(|v| v * k).collect(), c * k))
                        }
                        _ => None,
                    },
                    BinOp::Div => match rf {
                        Some(k) if k != 0.0 => {
                            let (a, c) = self.linear_expr(l, lets, nu)?;
                            Some((a.iter().map(|v| v / k).collect(), c / k))
                        }
                        _ => None,
                    },
                }
            }
            _ => None,
        }
    }

    fn horizon(&self, ast: &AstFile, model_pos: Pos) -> Res<Horizon> {
        const KEYS: [&str; 5] = ["N", "dt", "Tc", "integrator", "substeps"];
        let mut found: Option<(&Vec<(Name, AExpr)>, Pos)> = None;
        for it in &ast.items {
            if let Item::Horizon(entries, pos) = &it.item {
                if let Some((_, p)) = found {
                    return Err(self.err(
                        *pos,
                        format!("duplicate `horizon` (first at {}:{})", p.line, p.column),
                    ));
                }
                found = Some((entries, *pos));
            }
        }
        let Some((entries, hpos)) = found else {
            return Err(self.err(
                model_pos,
                "missing `horizon { N = .., dt = .., Tc = .., integrator = rk4, substeps = .. }`",
            ));
        };
        let mut vals: [Option<&AExpr>; 5] = [None; 5];
        for (k, e) in entries {
            let Some(slot) = KEYS.iter().position(|key| *key == k.s) else {
                let hint = match suggestion(&k.s, KEYS) {
                    h if h.is_empty() => {
                        "; expected `N`, `dt`, `Tc`, `integrator` or `substeps`".to_string()
                    }
                    h => h,
                };
                return Err(self.err(k.pos, format!("unknown horizon key `{}`{hint}", k.s)));
            };
            if vals[slot].is_some() {
                return Err(self.err(k.pos, format!("duplicate horizon key `{}`", k.s)));
            }
            vals[slot] = Some(e);
        }
        if let Some(i) = vals.iter().position(Option::is_none) {
            return Err(self.err(hpos, format!("horizon is missing `{}`", KEYS[i])));
        }
        let get = |i: usize| vals[i].ok_or_else(|| self.err(hpos, "horizon is incomplete"));
        let int = |i: usize| -> Res<usize> {
            let e = get(i)?;
            let v = self.const_value(e, &format!("horizon `{}`", KEYS[i]))?;
            if v.fract() != 0.0 || !(0.0..=1e6).contains(&v) {
                return Err(self.err(
                    e.pos(),
                    format!(
                        "horizon `{}` must be a non-negative integer, found {v:?}",
                        KEYS[i]
                    ),
                ));
            }
            Ok(v as usize)
        };
        let n = int(0)?;
        if n == 0 {
            return Err(self.err(get(0)?.pos(), "horizon `N` must be at least 1"));
        }
        let dt_e = get(1)?;
        let dt = self.const_value(dt_e, "horizon `dt`")?;
        if dt <= 0.0 {
            return Err(self.err(
                dt_e.pos(),
                format!("horizon `dt` must be positive, found {dt}"),
            ));
        }
        let tc = int(2)?;
        if tc == 0 || tc > n {
            return Err(self.err(
                get(2)?.pos(),
                format!("horizon `Tc` must be between 1 and N = {n}, found {tc}"),
            ));
        }
        let integ = get(3)?;
        let integrator = match integ {
            AExpr::Name(k) if k.s == "rk4" => IntegratorKind::Rk4,
            AExpr::Name(k) => {
                return Err(self.err(
                    k.pos,
                    format!(
                        "unknown integrator `{}`{}",
                        k.s,
                        match suggestion(&k.s, ["rk4"]) {
                            s if s.is_empty() => "; expected `rk4`".to_string(),
                            s => s,
                        }
                    ),
                ));
            }
            other => {
                return Err(self.err(other.pos(), "horizon `integrator` must be a name: `rk4`"));
            }
        };
        let substeps = int(4)?;
        if substeps == 0 {
            return Err(self.err(get(4)?.pos(), "horizon `substeps` must be at least 1"));
        }
        Ok(Horizon {
            n,
            dt,
            tc,
            integrator,
            substeps,
        })
    }

    fn mode(
        &self,
        n: &Name,
        sections: &[(Name, Vec<(Name, AExpr)>)],
        doc: &str,
        params: &[Param],
    ) -> Res<Mode> {
        const SECTIONS: [&str; 3] = ["outputs", "inputs", "terminal"];
        let mut ws: [Option<Vec<(usize, Weight)>>; 3] = [None, None, None];
        for (sec, entries) in sections {
            let Some(si) = SECTIONS.iter().position(|s| *s == sec.s) else {
                return Err(self.err(
                    sec.pos,
                    format!(
                        "mode `{}`: unknown section `{}`{}",
                        n.s,
                        sec.s,
                        match suggestion(&sec.s, SECTIONS) {
                            s if s.is_empty() =>
                                "; expected `outputs`, `inputs` or `terminal`".to_string(),
                            s => s,
                        }
                    ),
                ));
            };
            if ws[si].is_some() {
                return Err(self.err(
                    sec.pos,
                    format!("mode `{}`: duplicate section `{}`", n.s, sec.s),
                ));
            }
            let kind = if si == 1 { Kind::Input } else { Kind::Output };
            let mut list: Vec<(usize, Weight)> = Vec::new();
            for (key, w) in entries {
                let idx = match self.names.get(&key.s) {
                    Some((k, i, _)) if *k == kind => *i,
                    found => {
                        let cands = self.of_kind(kind);
                        let what = if let Some((k, _, _)) = found {
                            format!(" (`{}` is {})", key.s, k.a())
                        } else {
                            suggestion(&key.s, cands.iter().map(String::as_str))
                        };
                        return Err(self.err(
                            key.pos,
                            format!(
                                "mode `{}`: unknown {} `{}` in `{}`{what}",
                                n.s,
                                kind.word(),
                                key.s,
                                sec.s
                            ),
                        ));
                    }
                };
                if list.iter().any(|(i, _)| *i == idx) {
                    return Err(self.err(
                        key.pos,
                        format!(
                            "mode `{}`: `{}` is weighted twice in `{}`",
                            n.s, key.s, sec.s
                        ),
                    ));
                }
                let what = format!("mode `{}`: the weight of `{}`", n.s, key.s);
                let weight = match w {
                    AExpr::Name(pn)
                        if matches!(self.names.get(&pn.s), Some((Kind::Param, _, _))) =>
                    {
                        let pi = self.names.get(&pn.s).map_or(0, |x| x.1);
                        let d = params.get(pi).map_or(0.0, |p| p.default);
                        if !is_finite_nonneg(d) {
                            return Err(self.err(
                                pn.pos,
                                format!(
                                    "{what} is param `{}` whose default {d:?} is negative",
                                    pn.s
                                ),
                            ));
                        }
                        Weight::Param(pi)
                    }
                    other => {
                        let v = self
                            .const_value(other, &format!("{what} (a number, constant or param)"))?;
                        if v < 0.0 {
                            return Err(
                                self.err(other.pos(), format!("{what} is negative ({v:?})"))
                            );
                        }
                        Weight::Value(v)
                    }
                };
                list.push((idx, weight));
            }
            list.sort_by_key(|(i, _)| *i);
            ws[si] = Some(list);
        }
        let [o, i, t] = ws;
        Ok(Mode {
            name: n.s.clone(),
            output_weights: o.unwrap_or_default(),
            input_weights: i.unwrap_or_default(),
            terminal_weights: t.unwrap_or_default(),
            doc: doc.to_string(),
            pos: n.pos,
        })
    }

    fn mode_index(&self, n: &Name, modes: &[Mode], ctl: &str) -> Res<usize> {
        modes.iter().position(|m| m.name == n.s).ok_or_else(|| {
            self.err(
                n.pos,
                format!(
                    "controller `{ctl}`: unknown mode `{}`{}",
                    n.s,
                    suggestion(&n.s, modes.iter().map(|m| m.name.as_str()))
                ),
            )
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn controller(
        &self,
        name: &Name,
        list: &[Name],
        modes_pos: Option<Pos>,
        initial: &Option<Name>,
        switches: &[crate::parse::ASwitch],
        doc: &str,
        modes: &[Mode],
    ) -> Res<ControllerSpec> {
        if modes_pos.is_none() {
            return Err(self.err(
                name.pos,
                format!("controller `{}` has no `modes` list", name.s),
            ));
        }
        let mut idx: Vec<usize> = Vec::new();
        for m in list {
            let i = self.mode_index(m, modes, &name.s)?;
            if idx.contains(&i) {
                return Err(self.err(
                    m.pos,
                    format!("controller `{}`: mode `{}` is listed twice", name.s, m.s),
                ));
            }
            idx.push(i);
        }
        let not_in = |m: &Name| {
            self.err(
                m.pos,
                format!(
                    "controller `{}`: mode `{}` is not in its `modes` list",
                    name.s, m.s
                ),
            )
        };
        let initial = match initial {
            Some(m) => {
                let i = self.mode_index(m, modes, &name.s)?;
                if !idx.contains(&i) {
                    return Err(not_in(m));
                }
                i
            }
            None => idx[0],
        };
        let mut out = Vec::new();
        for s in switches {
            let from = self.mode_index(&s.from, modes, &name.s)?;
            let to = self.mode_index(&s.to, modes, &name.s)?;
            for (m, i) in [(&s.from, from), (&s.to, to)] {
                if !idx.contains(&i) {
                    return Err(not_in(m));
                }
            }
            if from == to {
                return Err(self.err(
                    s.to.pos,
                    format!(
                        "controller `{}`: a switch from `{}` to itself",
                        name.s, s.from.s
                    ),
                ));
            }
            let what = format!("the guard of switch `{} -> {}`", s.from.s, s.to.s);
            let guard = self.guard(&s.guard, &what)?;
            out.push(Switch {
                from,
                to,
                guard,
                latch: s.latch,
                pos: s.pos,
            });
        }
        // Without latching, leaving a mode returns to where the switch came from; that is
        // only well defined when the mode is entered by that one switch.
        for (k, sw) in out.iter().enumerate() {
            if let Some(other) = out.iter().enumerate().find_map(|(j, o)| {
                (j != k && o.to == sw.to && (!sw.latch || !o.latch)).then_some(j)
            }) {
                let (first, second) = (k.min(other), k.max(other));
                let ast = &switches[second];
                return Err(self.err(
                    ast.pos,
                    format!(
                        "controller `{}`: mode `{}` is entered by two switches (`{} -> {}` at {}:{} and this one) and one of them does not latch, so where to return is ambiguous; make both `latch`",
                        name.s,
                        ast.to.s,
                        switches[first].from.s,
                        switches[first].to.s,
                        switches[first].pos.line,
                        switches[first].pos.column
                    ),
                ));
            }
        }
        Ok(ControllerSpec {
            name: name.s.clone(),
            modes: idx,
            initial,
            switches: out,
            doc: doc.to_string(),
            pos: name.pos,
        })
    }

    fn guard(&self, g: &AGuard, what: &str) -> Res<Guard> {
        Ok(match g {
            AGuard::Cmp(op, a, b) => Guard::Cmp(
                *op,
                self.resolve(a, Scope::NoInput(what))?,
                self.resolve(b, Scope::NoInput(what))?,
            ),
            AGuard::And(a, b) => Guard::And(
                Box::new(self.guard(a, what)?),
                Box::new(self.guard(b, what)?),
            ),
            AGuard::Or(a, b) => Guard::Or(
                Box::new(self.guard(a, what)?),
                Box::new(self.guard(b, what)?),
            ),
            AGuard::Not(a) => Guard::Not(Box::new(self.guard(a, what)?)),
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::parse_str;
    use crate::spec::{BinOp, CmpOp, Expr, Guard, ModelSpec, UnOp, Weight};

    fn ok(src: &str) -> ModelSpec {
        parse_str(src, "t.nmpc").unwrap_or_else(|e| panic!("{e}"))
    }

    /// A spec around one `der`, `output` and `constraint` line.
    fn wrap(der: &str, output: &str, constraint: &str, mode: &str) -> String {
        format!(
            "/// Line one.\n///\n/// Line three.\nmodel t;\nconst k = 2.0;\nparam p = 1.0;\nparam w = 3.0;\n\
             state x;\nstate y;\ninput u in -1.0..=1.0;\n{der}\nder y = x;\n{output}\n{constraint}\n\
             horizon {{ N = 3, dt = 0.5, Tc = 2, integrator = rk4, substeps = 4 }}\n{mode}\n\
             controller c {{ modes m; }}\n"
        )
    }

    fn base(line: &str) -> ModelSpec {
        ok(&wrap(
            line,
            "output o = x;",
            "constraint g: o <= 1.0;",
            "mode m { outputs { o: 1.0 } }",
        ))
    }

    /// Every index in range and every let/output ordering invariant of `spec.rs`.
    fn check_invariants(s: &ModelSpec) {
        fn walk(e: &Expr, f: &mut dyn FnMut(&Expr)) {
            f(e);
            match e {
                Expr::Unary(_, a) | Expr::Powi(a, _) => walk(a, f),
                Expr::Binary(_, a, b) => {
                    walk(a, f);
                    walk(b, f);
                }
                Expr::Call(_, args) => args.iter().for_each(|a| walk(a, f)),
                _ => {}
            }
        }
        let in_range = |e: &Expr| match *e {
            Expr::Const(i) => assert!(i < s.consts.len()),
            Expr::Param(i) => assert!(i < s.params.len()),
            Expr::State(i) => assert!(i < s.states.len()),
            Expr::Input(i) => assert!(i < s.inputs.len()),
            Expr::Let(i) => assert!(i < s.lets.len()),
            Expr::Output(i) => assert!(i < s.outputs.len()),
            _ => {}
        };
        for (j, l) in s.lets.iter().enumerate() {
            walk(&l.expr, &mut |e| {
                in_range(e);
                assert!(!matches!(e, Expr::Output(_)), "let uses an output");
                if let Expr::Let(i) = e {
                    assert!(*i < j, "let order");
                }
            });
        }
        for c in &s.consts {
            assert!(c.value.is_finite());
        }
        for i in &s.inputs {
            assert!(i.lo <= i.hi);
        }
        for c in &s.constraints {
            assert!(c.lo <= c.hi);
        }
        for st in &s.states {
            walk(&st.der, &mut |e| in_range(e));
        }
        for m in &s.modes {
            for w in [&m.output_weights, &m.input_weights, &m.terminal_weights] {
                assert!(w.windows(2).all(|p| p[0].0 < p[1].0), "weights sorted");
            }
        }
    }

    #[test]
    fn fish_satisfies_invariants() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../fish/specs/robotic_fish.nmpc");
        let s = crate::parse_file(&path).unwrap_or_else(|e| panic!("{e}"));
        check_invariants(&s);
    }

    #[test]
    fn precedence_and_unary_minus() {
        let s = base("der x = -y * 2.0 + k / p;");
        check_invariants(&s);
        let want = Expr::Binary(
            BinOp::Add,
            Box::new(Expr::Binary(
                BinOp::Mul,
                Box::new(Expr::Unary(UnOp::Neg, Box::new(Expr::State(1)))),
                Box::new(Expr::Num(2.0)),
            )),
            Box::new(Expr::Binary(
                BinOp::Div,
                Box::new(Expr::Const(0)),
                Box::new(Expr::Param(0)),
            )),
        );
        assert_eq!(s.states[0].der, want);
    }

    #[test]
    fn powi_with_negative_exponent() {
        let s = base("der x = powi(y + u, -2);");
        assert_eq!(
            s.states[0].der,
            Expr::Powi(
                Box::new(Expr::Binary(
                    BinOp::Add,
                    Box::new(Expr::State(1)),
                    Box::new(Expr::Input(0))
                )),
                -2
            )
        );
    }

    #[test]
    fn constraint_forms() {
        let bounds = |c: &str| {
            let s = ok(&wrap("der x = u;", "output o = x;", c, "mode m { }"));
            (
                s.constraints[0].lo,
                s.constraints[0].hi,
                s.constraints[0].soft,
            )
        };
        let inf = f64::INFINITY;
        assert_eq!(bounds("constraint g: o >= 1.0;"), (1.0, inf, None));
        assert_eq!(bounds("constraint g: o <= k;"), (-inf, 2.0, None));
        assert_eq!(bounds("constraint g: 0.5 <= o;"), (0.5, inf, None));
        assert_eq!(bounds("constraint g: 0.5 >= o;"), (-inf, 0.5, None));
        assert_eq!(bounds("constraint g: -1.0 <= o <= k;"), (-1.0, 2.0, None));
        assert_eq!(
            bounds("constraint g: 3.0 >= x + y >= -3.0;"),
            (-3.0, 3.0, None)
        );
        assert_eq!(
            bounds("constraint g: o >= 0.0, soft(k, 1e5);"),
            (0.0, inf, Some((2.0, 1e5)))
        );
    }

    #[test]
    fn docs_weights_and_guards() {
        let s = ok(&wrap(
            "der x = u;",
            "output o = x;\noutput q = 2.0 * o;",
            "constraint g: q <= 1.0;",
            "mode m { terminal { q: k } outputs { q: w, o: 1.0 } inputs { u: 0.5 } }",
        )
        .replace(
            "controller c { modes m; }",
            "mode n { }\ncontroller c { modes m, n; initial n; switch n -> m when !(q < p) && x >= 0.0 || y > k; }",
        ));
        check_invariants(&s);
        assert_eq!(s.doc, "Line one.\n\nLine three.");
        let m = &s.modes[0];
        assert_eq!(
            m.output_weights,
            vec![(0, Weight::Value(1.0)), (1, Weight::Param(1))]
        );
        assert_eq!(m.terminal_weights, vec![(1, Weight::Value(2.0))]);
        assert_eq!(m.input_weights, vec![(0, Weight::Value(0.5))]);
        let c = &s.controllers[0];
        assert_eq!((c.modes.clone(), c.initial), (vec![0, 1], 1));
        let sw = &c.switches[0];
        assert_eq!((sw.from, sw.to, sw.latch), (1, 0, false));
        // `&&` binds tighter than `||`.
        let Guard::Or(l, r) = &sw.guard else {
            panic!("{:?}", sw.guard)
        };
        assert!(matches!(&**l, Guard::And(a, _) if matches!(&**a, Guard::Not(_))));
        assert_eq!(**r, Guard::Cmp(CmpOp::Gt, Expr::State(1), Expr::Const(0)));
    }

    #[test]
    fn comments_and_block_comments_are_ignored() {
        let s = base("der x = /* a (comment */ y; // trailing (");
        assert_eq!(s.states[0].der, Expr::State(1));
    }
}
