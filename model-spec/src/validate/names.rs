//! The table of value names: declaration (one namespace for consts, params, states,
//! inputs, lets and outputs), lookup by kind, and "did you mean" suggestions.

use super::{Kind, Res, Validator};
use crate::error::{SpecError, suggestion};
use crate::parse::{AstFile, Item, Name};

impl Validator<'_> {
    pub(super) fn declare(&mut self, n: &Name, kind: Kind, index: usize) -> Res<()> {
        if n.s == super::expr::BUILTIN_PI {
            return Err(self.err(
                n.pos,
                "`pi` is the built-in constant 3.141592653589793 and cannot be declared; choose another name",
            ));
        }
        if let Some((k, _, p)) = self.names.get(&n.s) {
            return Err(self.err(
                n.pos,
                format!(
                    "duplicate name `{}`: already declared as {} at {}",
                    n.s,
                    k.a(),
                    self.loc(*p, n.pos)
                ),
            ));
        }
        self.names.insert(n.s.clone(), (kind, index, n.pos));
        self.order.push(n.s.clone());
        Ok(())
    }

    pub(super) fn unknown_name(&self, n: &Name) -> SpecError {
        self.err(
            n.pos,
            format!(
                "unknown name `{}`{}",
                n.s,
                suggestion(&n.s, self.order.iter().map(String::as_str))
            ),
        )
    }

    /// Declares every value name, in file order, and returns the number of states; a model
    /// needs at least one state and one input.
    pub(super) fn declare_names(&mut self, ast: &AstFile, model_name: &Name) -> Res<usize> {
        let (mut nc, mut np, mut ns, mut ni, mut nl, mut no) = (0, 0, 0, 0, 0, 0);
        for it in &ast.items {
            let (n, kind, counter) = match &it.item {
                Item::Const(n, _) => (n, Kind::Const, &mut nc),
                Item::Param(n, _) => (n, Kind::Param, &mut np),
                Item::State(n, _) => (n, Kind::State, &mut ns),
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
        Ok(ns)
    }

    pub(super) fn of_kind(&self, kind: Kind) -> Vec<String> {
        self.order
            .iter()
            .filter(|s| self.names.get(*s).is_some_and(|(k, _, _)| *k == kind))
            .cloned()
            .collect()
    }

    pub(super) fn param_index(&self, n: &Name, ctx: &str) -> Res<usize> {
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

    pub(super) fn name_of(&self, kind: Kind, i: usize) -> String {
        self.of_kind(kind).get(i).cloned().unwrap_or_default()
    }
}
