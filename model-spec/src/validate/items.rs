//! The declarations: constants, params, the target, inputs, lets, states with their
//! derivatives, and outputs.

use super::{Kind, Res, Scope, Validator};
use crate::error::suggestion;
use crate::parse::{AstFile, Item};
use crate::spec::{Const, Expr, Input, Let, Output, Param, Pos, State};

impl Validator<'_> {
    /// Resolves and folds the constants, in order (a constant may use only earlier ones).
    pub(super) fn resolve_consts(&mut self, ast: &AstFile) -> Res<()> {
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
        Ok(())
    }

    /// The params with their constant defaults.
    pub(super) fn params(&self, ast: &AstFile) -> Res<Vec<Param>> {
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
        Ok(params)
    }

    /// The optional `target X, Y;`: two params.
    pub(super) fn target(&self, ast: &AstFile) -> Res<Option<(usize, usize)>> {
        let mut target = None;
        let mut target_pos: Option<Pos> = None;
        for it in &ast.items {
            if let Item::Target(x, y, pos) = &it.item {
                if let Some(p) = target_pos {
                    return Err(self.err(
                        *pos,
                        format!("duplicate `target` (first at {})", self.loc(p, *pos)),
                    ));
                }
                target_pos = Some(*pos);
                let ix = self.param_index(x, "target")?;
                let iy = self.param_index(y, "target")?;
                target = Some((ix, iy));
            }
        }
        Ok(target)
    }

    /// The inputs with their constant bounds.
    pub(super) fn inputs(&self, ast: &AstFile) -> Res<Vec<Input>> {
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
        Ok(inputs)
    }

    /// The lets, in order (a let may use only earlier lets), recording for each the input it
    /// uses, if any.
    pub(super) fn lets(&mut self, ast: &AstFile) -> Res<Vec<Let>> {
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
                lets.push(Let {
                    name: n.s.clone(),
                    expr,
                    doc: it.doc.clone(),
                    pos: n.pos,
                });
            }
        }
        Ok(lets)
    }

    /// The states, each with its one `der` (`ns` states are declared).
    pub(super) fn states(&self, ast: &AstFile, ns: usize) -> Res<Vec<State>> {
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
                            "duplicate `der {}` (first at {})",
                            n.s,
                            self.loc(*first, n.pos)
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
            if let Item::State(n, _) = &it.item {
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
        Ok(states)
    }

    /// The outputs (they may use each other, acyclically).
    pub(super) fn outputs(&self, ast: &AstFile) -> Res<Vec<Output>> {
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
        Ok(outputs)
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
}
