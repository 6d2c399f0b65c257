//! Cost modes (weights on outputs, inputs and the terminal state) and controllers (sets of
//! modes with guarded switches between them).

use super::{Kind, Res, Scope, Validator, is_finite_nonneg};
use crate::error::suggestion;
use crate::parse::{AExpr, AGuard, ASwitch, AstFile, Item, Name};
use crate::spec::{ControllerSpec, Guard, Mode, Param, Pos, Switch, Weight};

impl Validator<'_> {
    /// The modes, at least one.
    pub(super) fn modes(
        &self,
        ast: &AstFile,
        params: &[Param],
        model_name: &Name,
    ) -> Res<Vec<Mode>> {
        let mut modes: Vec<Mode> = Vec::new();
        for it in &ast.items {
            if let Item::Mode(n, sections) = &it.item {
                if let Some(m) = modes.iter().find(|m| m.name == n.s) {
                    return Err(self.err(
                        n.pos,
                        format!(
                            "duplicate mode `{}` (first at {})",
                            n.s,
                            self.loc(m.pos, n.pos)
                        ),
                    ));
                }
                let m = self.mode(n, sections, &it.doc, params)?;
                modes.push(m);
            }
        }
        if modes.is_empty() {
            return Err(self.err(
                model_name.pos,
                format!("model `{}` declares no `mode` (the cost)", model_name.s),
            ));
        }
        Ok(modes)
    }

    /// The controllers, at least one.
    pub(super) fn controllers(
        &self,
        ast: &AstFile,
        modes: &[Mode],
        model_name: &Name,
    ) -> Res<Vec<ControllerSpec>> {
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
                            "duplicate controller `{}` (first at {})",
                            name.s,
                            self.loc(c.pos, name.pos)
                        ),
                    ));
                }
                let c =
                    self.controller(name, list, *modes_pos, initial, switches, &it.doc, modes)?;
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
        Ok(controllers)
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
        switches: &[ASwitch],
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
