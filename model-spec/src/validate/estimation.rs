//! The estimation model: `measure` items and the `process_noise` block.

use super::{Kind, Res, Scope, Validator};
use crate::error::suggestion;
use crate::parse::{AExpr, AstFile, Item};
use crate::spec::{Estimation, Expr, Measurement, State};

impl Validator<'_> {
    /// The estimation model, when the spec has a `measure` item; a `process_noise` block
    /// without one is an error (nothing would use it).
    pub(super) fn estimation(&self, ast: &AstFile, states: &[State]) -> Res<Option<Estimation>> {
        let mut measurements: Vec<Measurement> = Vec::new();
        let mut process_noise = vec![Expr::Num(0.0); states.len()];
        let mut block_pos = None;
        for it in &ast.items {
            match &it.item {
                Item::Measure {
                    name,
                    expr,
                    noise,
                    noise_pos: _,
                    angle,
                } => {
                    if let Some(first) = measurements.iter().find(|m| m.name == name.s) {
                        return Err(self.err(
                            name.pos,
                            format!(
                                "duplicate measurement `{}` (first at {})",
                                name.s,
                                self.loc(first.pos, name.pos)
                            ),
                        ));
                    }
                    let what = format!("measurement `{}`", name.s);
                    let expr = match expr {
                        Some(e) => self.resolve(e, Scope::Measure(&what))?,
                        None => match self.names.get(&name.s) {
                            Some((Kind::State, i, _)) => Expr::State(*i),
                            _ => {
                                let states = self.of_kind(Kind::State);
                                return Err(self.err(
                                    name.pos,
                                    format!(
                                        "`measure {}` without `= expr` measures a state, and `{}` is not one{}",
                                        name.s,
                                        name.s,
                                        suggestion(&name.s, states.iter().map(String::as_str))
                                    ),
                                ));
                            }
                        },
                    };
                    let noise = self.noise(noise, &format!("the noise of {what}"))?;
                    measurements.push(Measurement {
                        name: name.s.clone(),
                        expr,
                        noise,
                        angle: *angle,
                        doc: it.doc.clone(),
                        pos: name.pos,
                    });
                }
                Item::ProcessNoise(entries, pos) => {
                    if let Some(p) = block_pos {
                        return Err(self.err(
                            *pos,
                            format!(
                                "duplicate `process_noise` block (first at {})",
                                self.loc(p, *pos)
                            ),
                        ));
                    }
                    block_pos = Some(*pos);
                    let mut seen = vec![false; states.len()];
                    for (n, e) in entries {
                        let i = match self.names.get(&n.s) {
                            Some((Kind::State, i, _)) => *i,
                            _ => {
                                let states = self.of_kind(Kind::State);
                                return Err(self.err(
                                    n.pos,
                                    format!(
                                        "`process_noise` lists `{}`, which is not a state{}",
                                        n.s,
                                        suggestion(&n.s, states.iter().map(String::as_str))
                                    ),
                                ));
                            }
                        };
                        if seen[i] {
                            return Err(self.err(
                                n.pos,
                                format!("`process_noise` lists state `{}` twice", n.s),
                            ));
                        }
                        seen[i] = true;
                        process_noise[i] =
                            self.noise(e, &format!("the process noise of state `{}`", n.s))?;
                    }
                }
                _ => {}
            }
        }
        if measurements.is_empty() {
            if let Some(p) = block_pos {
                return Err(self.err(
                    p,
                    "`process_noise` without a `measure` item: the estimator needs at least one measurement",
                ));
            }
            return Ok(None);
        }
        Ok(Some(Estimation {
            measurements,
            process_noise,
        }))
    }

    /// A noise level: an expression of numbers, consts and params; when it folds to a
    /// constant, that constant must be finite and non-negative.
    fn noise(&self, e: &AExpr, what: &str) -> Res<Expr> {
        let r = self.resolve(e, Scope::Measure(what))?;
        if let Some(bad) = first_state_like(&r) {
            return Err(self.err(
                e.pos(),
                format!("{what} uses {bad}; a noise level is a function of consts and params only"),
            ));
        }
        if !uses_param(&r) {
            let v = self.fold(&r);
            if !(v.is_finite() && v >= 0.0) {
                return Err(self.err(
                    e.pos(),
                    format!("{what} must be a finite standard deviation >= 0 (it is {v:?})"),
                ));
            }
        }
        Ok(r)
    }
}

/// The first state, let or output an expression uses, as text.
fn first_state_like(e: &Expr) -> Option<&'static str> {
    match e {
        Expr::State(_) => Some("a state"),
        Expr::Let(_) => Some("a let"),
        Expr::Output(_) => Some("an output"),
        Expr::Input(_) => Some("an input"),
        Expr::Unary(_, a) | Expr::Powi(a, _) => first_state_like(a),
        Expr::Binary(_, a, b) => first_state_like(a).or_else(|| first_state_like(b)),
        Expr::Call(_, args) => args.iter().find_map(first_state_like),
        Expr::Num(_) | Expr::Const(_) | Expr::Param(_) => None,
    }
}

/// Whether an expression uses a param.
fn uses_param(e: &Expr) -> bool {
    match e {
        Expr::Param(_) => true,
        Expr::Unary(_, a) | Expr::Powi(a, _) => uses_param(a),
        Expr::Binary(_, a, b) => uses_param(a) || uses_param(b),
        Expr::Call(_, args) => args.iter().any(uses_param),
        _ => false,
    }
}
