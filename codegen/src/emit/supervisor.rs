//! The mode logic: the cost weights of each mode (`weights`), the switch guards and
//! `next_mode`, which picks the mode from the measured state.

use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};
use tsov_model_spec::spec::{CmpOp, Guard, Weight};

use super::{Emitter, bullet, paren};
use crate::literal::{doc, f64_tokens};
use crate::text::guard_text;

impl Emitter<'_> {
    fn weight(&self, w: &Weight) -> (TokenStream, bool) {
        match w {
            Weight::Value(v) => (f64_tokens(*v), false),
            Weight::Param(i) => {
                let (p, i) = (self.a("p"), self.index("param", &self.spec.params[*i].name));
                (quote!(#p[#i]), true)
            }
        }
    }

    pub(super) fn weights_fn(&self) -> TokenStream {
        let s = self.spec;
        let (q, r, qt) = (self.a("q"), self.a("r"), self.a("q_terminal"));
        let mut uses_p = false;
        let mut arms = Vec::new();
        for m in &s.modes {
            let mut set = TokenStream::new();
            for (arr, ws, module, names) in [
                (
                    q,
                    &m.output_weights,
                    "output",
                    s.outputs.iter().map(|o| &o.name).collect::<Vec<_>>(),
                ),
                (
                    r,
                    &m.input_weights,
                    "input",
                    s.inputs.iter().map(|o| &o.name).collect(),
                ),
                (
                    qt,
                    &m.terminal_weights,
                    "output",
                    s.outputs.iter().map(|o| &o.name).collect(),
                ),
            ] {
                for (i, w) in ws {
                    let (w, up) = self.weight(w);
                    uses_p |= up;
                    let idx = self.index(module, names[*i]);
                    set.extend(quote!(#arr[#idx] = #w;));
                }
            }
            let m = self.index("mode", &m.name);
            arms.push((m, set));
        }
        let mode_arg = self.arg_used("mode", !arms.is_empty());
        let mut chain = TokenStream::new();
        for (k, (m, set)) in arms.iter().enumerate() {
            if k > 0 {
                chain.extend(quote!(else));
            }
            chain.extend(quote!(if #mode_arg == #m { #set }));
        }
        let pa = self.arg_used("p", uses_p);
        let mut d = String::from(
            "Cost weights per mode (`Σ q_i y_i² + Σ r_j u_j²`, terminal `q_terminal` added at k = N):\n\n",
        );
        for m in &s.modes {
            let list = |ws: &Vec<(usize, Weight)>, names: &dyn Fn(usize) -> String| -> String {
                let v: Vec<String> = ws
                    .iter()
                    .map(|(i, w)| match w {
                        Weight::Value(v) => format!("{}: {v}", names(*i)),
                        Weight::Param(p) => format!("{}: {}", names(*i), s.params[*p].name),
                    })
                    .collect();
                if v.is_empty() {
                    "none".to_string()
                } else {
                    v.join(", ")
                }
            };
            let on = |i: usize| s.outputs[i].name.clone();
            let inn = |i: usize| s.inputs[i].name.clone();
            d.push_str(&bullet(&format!(
                "`{}` (spec line {}): outputs {{{}}}, inputs {{{}}}, terminal {{{}}}{}",
                m.name,
                m.pos.line,
                list(&m.output_weights, &on),
                list(&m.input_weights, &inn),
                list(&m.terminal_weights, &on),
                if m.doc.is_empty() {
                    String::new()
                } else {
                    format!(" — {}", m.doc.trim())
                }
            )));
        }
        let d = doc(&d);
        quote! {
            #d
            fn weights(&self, #mode_arg: usize, #pa: &[f64; NP], #q: &mut [f64; NY], #r: &mut [f64; NU], #qt: &mut [f64; NY]) {
                *#q = [0.0; NY];
                *#r = [0.0; NU];
                *#qt = [0.0; NY];
                #chain
            }
        }
    }

    fn guard_fn_name(&self, c: usize, k: usize) -> Ident {
        format_ident!("guard_{}_{}", self.spec.controllers[c].name, k)
    }

    pub(super) fn next_mode_fn(&self) -> TokenStream {
        let s = self.spec;
        let (x, p) = (self.a("x"), self.a("p"));
        let mode = self.a("mode");
        let controller = self.a("controller");
        let mut blocks = TokenStream::new();
        let mut any = false;
        for (ci, c) in s.controllers.iter().enumerate() {
            if c.switches.is_empty() {
                continue;
            }
            any = true;
            let cid = self.index("controller", &c.name);
            for (k, sw) in c.switches.iter().enumerate() {
                let f = self.guard_fn_name(ci, k);
                let (from, to) = (
                    self.index("mode", &s.modes[sw.from].name),
                    self.index("mode", &s.modes[sw.to].name),
                );
                blocks.extend(quote! {
                    if #controller == #cid && #mode == #from && #f(#x, #p) { return #to; }
                });
            }
            for (k, sw) in c.switches.iter().enumerate().filter(|(_, sw)| !sw.latch) {
                let f = self.guard_fn_name(ci, k);
                let (from, to) = (
                    self.index("mode", &s.modes[sw.from].name),
                    self.index("mode", &s.modes[sw.to].name),
                );
                blocks.extend(quote! {
                    if #controller == #cid && #mode == #to && !#f(#x, #p) { return #from; }
                });
            }
        }
        let (ca, xa, pa) = (
            self.arg_used("controller", any),
            self.arg_used("x", any),
            self.arg_used("p", any),
        );
        let d = doc(
            "The mode the controller should be in at measured state `x`, given it is in `mode` now. \
             The switches of the controller whose `from` is `mode` are tried in spec order and the \
             first whose guard holds wins; then a non-latching switch whose `to` is `mode` returns \
             to its `from` when its guard no longer holds. Otherwise (also for an unknown \
             controller or mode) `mode` is returned unchanged.",
        );
        quote! {
            #d
            fn next_mode(&self, #ca: usize, #mode: usize, #xa: &[f64; NX], #pa: &[f64; NP]) -> usize {
                #blocks
                #mode
            }
        }
    }

    fn guard_expr(
        &self,
        g: &Guard,
        ops: &mut std::vec::IntoIter<TokenStream>,
    ) -> (TokenStream, u8) {
        match g {
            Guard::Cmp(op, _, _) => {
                let a = ops.next().unwrap_or_default();
                let b = ops.next().unwrap_or_default();
                let t = match op {
                    CmpOp::Lt => quote!(#a < #b),
                    CmpOp::Le => quote!(#a <= #b),
                    CmpOp::Gt => quote!(#a > #b),
                    CmpOp::Ge => quote!(#a >= #b),
                };
                (t, 3)
            }
            Guard::And(a, b) => {
                let (a, pa) = self.guard_expr(a, ops);
                let (b, pb) = self.guard_expr(b, ops);
                let (a, b) = (paren(a, pa, 2), paren(b, pb, 2));
                (quote!(#a && #b), 2)
            }
            Guard::Or(a, b) => {
                let (a, pa) = self.guard_expr(a, ops);
                let (b, pb) = self.guard_expr(b, ops);
                let (a, b) = (paren(a, pa, 1), paren(b, pb, 1));
                (quote!(#a || #b), 1)
            }
            Guard::Not(a) => {
                let (a, _) = self.guard_expr(a, ops);
                (quote!(!(#a)), 4)
            }
        }
    }

    pub(super) fn guard_fns(&self) -> TokenStream {
        let s = self.spec;
        let mut out = TokenStream::new();
        let mut k_all = 0;
        for (ci, c) in s.controllers.iter().enumerate() {
            for (k, sw) in c.switches.iter().enumerate() {
                let kernel = &self.low.guards[k_all];
                k_all += 1;
                let body = self.body(kernel);
                let stmts = body.stmts;
                let mut ops = body.roots.into_iter();
                let (e, _) = self.guard_expr(&sw.guard, &mut ops);
                let (xa, pa) = (
                    self.arg_used("x", body.reads.x),
                    self.arg_used("p", body.reads.p),
                );
                let f = self.guard_fn_name(ci, k);
                let d = doc(&format!(
                    "Guard of controller `{}`'s switch `{} -> {}` (spec line {}{}): `{}`.",
                    c.name,
                    s.modes[sw.from].name,
                    s.modes[sw.to].name,
                    sw.pos.line,
                    if sw.latch { ", latched" } else { "" },
                    guard_text(s, &sw.guard)
                ));
                out.extend(quote! {
                    #d
                    fn #f(#xa: &[f64; NX], #pa: &[f64; NP]) -> bool {
                        #stmts
                        #e
                    }
                });
            }
        }
        out
    }
}
