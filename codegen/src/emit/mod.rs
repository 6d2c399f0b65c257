//! Emission: kernels of the [`ExprGraph`](crate::graph::ExprGraph) to Rust tokens (`quote`).
//!
//! A kernel becomes straight-line code: the state, input and parameter arrays destructured
//! into the spec's names, one `let` per node that is used more than once (or that a spec
//! `let`/`output` names, which keeps its spec name), every single-use node inlined into its
//! parent, and one assignment per root (Jacobian entries one per line, structural zeros
//! never written).
//!
//! The emitter is split by what it writes: [`expr`] the tapes (the `let`s of shared nodes and
//! the expressions of a kernel's roots), [`kernels`] the trait impl and the first-order
//! kernels, [`tangent`] the forward and reverse products of one RK4 stage, [`rk4`] the fused
//! RK4 kernel, [`hessian`] the second-order kernels and [`congruence`] their contraction with
//! the stage tangents, [`supervisor`] the cost weights and the mode switching, and [`items`]
//! the module around them (dimensions, constants, index modules). What the kernels may skip
//! (inert states, columns that stay zero) comes from [`crate::sparsity`].

mod congruence;
mod estimator;
mod expr;
mod hessian;
mod items;
mod kernels;
mod mangle;

pub(crate) use mangle::mangle_upper;
mod rk4;
mod supervisor;
mod tangent;

use std::cell::Cell;
use std::collections::{BTreeMap, BTreeSet};

use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};
use tsov_model_spec::spec::ModelSpec;

use crate::literal::ident;
use crate::lower::{Kernel, Lowered, Target};
use crate::sparsity::inert_states;
use crate::{CodegenError, Options};

/// Item names the generated module defines itself; no spec name may take them.
const RESERVED: [&str; 19] = [
    "NC",
    "NX",
    "NU",
    "NP",
    "NY",
    "NH",
    "N",
    "TC",
    "NW",
    "NZ",
    "NG",
    "DT",
    "SPEC_PATH",
    "SPEC_SHA256",
    "Model",
    "Controller",
    "NM",
    "Estimator",
    "div_or_zero",
];

/// Which arrays a kernel body reads.
#[derive(Clone, Copy, Debug, Default)]
struct Reads {
    x: bool,
    u: bool,
    p: bool,
}

/// A kernel body: destructuring, shared `let`s, and the token of every root.
struct Body {
    stmts: TokenStream,
    roots: Vec<TokenStream>,
    reads: Reads,
}

/// Emits one lowered spec.
pub struct Emitter<'a> {
    spec: &'a ModelSpec,
    low: &'a Lowered,
    consts: Vec<Ident>,
    /// The upper-case identifier of each (index module, spec name), see [`mangle`].
    index_idents: BTreeMap<(String, String), String>,
    arg: BTreeMap<&'static str, Ident>,
    temp_prefix: &'static str,
    options: Options,
    /// Set when a rendered expression calls the module's `div_or_zero` (it is emitted only
    /// then, so that no module has an unused function).
    uses_div_or_zero: Cell<bool>,
}

/// A Markdown list item: `- ` then `text`, continuation lines indented.
fn bullet(text: &str) -> String {
    let mut out = String::from("- ");
    out.push_str(&text.trim_end().replace('\n', "\n  "));
    out.push('\n');
    out
}

fn paren(ts: TokenStream, prec: u8, min: u8) -> TokenStream {
    if prec < min { quote!((#ts)) } else { ts }
}

impl<'a> Emitter<'a> {
    /// Checks names and picks argument names that no spec name shadows.
    pub fn new(
        spec: &'a ModelSpec,
        low: &'a Lowered,
        options: Options,
    ) -> Result<Self, CodegenError> {
        let locals: BTreeSet<String> = spec
            .states
            .iter()
            .map(|s| s.name.clone())
            .chain(spec.inputs.iter().map(|s| s.name.clone()))
            .chain(spec.params.iter().map(|s| s.name.clone()))
            .chain(spec.lets.iter().map(|s| s.name.clone()))
            .chain(spec.outputs.iter().map(|s| s.name.clone()))
            .collect();
        let mut globals: BTreeMap<String, String> = RESERVED
            .iter()
            .map(|r| (r.to_string(), format!("the generated item `{r}`")))
            .collect();
        let taken: BTreeSet<String> = globals
            .keys()
            .cloned()
            .chain(locals.iter().cloned())
            .collect();
        let const_names: Vec<&str> = spec.consts.iter().map(|c| c.name.as_str()).collect();
        let const_idents = mangle::mangle_upper(&const_names, &taken);
        for (c, u) in spec.consts.iter().zip(&const_idents) {
            globals.insert(u.clone(), format!("the constant `{}`", c.name));
        }
        for l in &locals {
            if let Some(other) = globals.get(l) {
                return Err(CodegenError::NameClash(format!(
                    "`{l}` would clash with {other} in the generated code (a local binding \
                     named like a constant is a constant pattern in Rust, and one named like a \
                     function hides it)"
                )));
            }
        }
        let mut index_idents = BTreeMap::new();
        for (what, names) in [
            (
                "state",
                spec.states
                    .iter()
                    .map(|s| s.name.as_str())
                    .collect::<Vec<_>>(),
            ),
            (
                "input",
                spec.inputs.iter().map(|s| s.name.as_str()).collect(),
            ),
            (
                "param",
                spec.params.iter().map(|s| s.name.as_str()).collect(),
            ),
            (
                "output",
                spec.outputs.iter().map(|s| s.name.as_str()).collect(),
            ),
            (
                "constraint",
                spec.constraints.iter().map(|s| s.name.as_str()).collect(),
            ),
            ("mode", spec.modes.iter().map(|s| s.name.as_str()).collect()),
            (
                "controller",
                spec.controllers.iter().map(|s| s.name.as_str()).collect(),
            ),
            (
                "measurement",
                spec.estimation.as_ref().map_or_else(Vec::new, |e| {
                    e.measurements.iter().map(|m| m.name.as_str()).collect()
                }),
            ),
        ] {
            let idents = mangle::mangle_upper(&names, &BTreeSet::new());
            for (n, u) in names.iter().zip(idents) {
                index_idents.insert((what.to_string(), n.to_string()), u);
            }
        }
        let pick = |cands: &[&str]| -> Ident {
            let mut name = cands
                .iter()
                .find(|c| !locals.contains(**c))
                .map_or(cands[0].to_string(), |c| c.to_string());
            while locals.contains(&name) {
                name.push('_');
            }
            ident(&name)
        };
        let mut arg = BTreeMap::new();
        arg.insert("x", pick(&["x", "state", "x_arg"]));
        arg.insert("u", pick(&["u", "input", "u_arg"]));
        arg.insert("p", pick(&["p", "param", "p_arg"]));
        for a in [
            "xdot",
            "jx",
            "ju",
            "y",
            "jy",
            "h",
            "jh",
            "ydot",
            "q",
            "r",
            "q_terminal",
            "mode",
            "controller",
            "ta",
            "tb",
            "da",
            "db",
            "mu",
            "hxx",
            "hxu",
            "huu",
            "axx",
            "axu",
            "auu",
            "xbar",
            "z",
            "jz",
            "sz",
            "sq",
        ] {
            arg.insert(a, pick(&[a, &format!("{a}_out")]));
        }
        let temp_prefix = if locals
            .iter()
            .any(|n| n.starts_with('t') && n[1..].chars().all(|c| c.is_ascii_digit()))
        {
            "tmp"
        } else {
            "t"
        };
        Ok(Emitter {
            spec,
            low,
            consts: const_idents.iter().map(|u| ident(u)).collect(),
            index_idents,
            arg,
            temp_prefix,
            options,
            uses_div_or_zero: Cell::new(false),
        })
    }

    fn a(&self, name: &str) -> &Ident {
        &self.arg[name]
    }

    /// The argument ident, `_`-prefixed when the body does not read it.
    fn arg_used(&self, name: &str, used: bool) -> Ident {
        if used {
            self.a(name).clone()
        } else {
            format_ident!("_{}", self.a(name))
        }
    }

    fn index(&self, module: &str, name: &str) -> TokenStream {
        let m = ident(module);
        let c = ident(&self.index_ident(module, name));
        quote!(#m::#c)
    }

    /// The identifier of `name` in the index module `module` (`state`, `mode`, ...).
    fn index_ident(&self, module: &str, name: &str) -> String {
        self.index_idents
            .get(&(module.to_string(), name.to_string()))
            .cloned()
            .unwrap_or_else(|| name.to_uppercase())
    }

    /// `state::NAME` of state `i`.
    fn st(&self, i: usize) -> TokenStream {
        self.index("state", &self.spec.states[i].name)
    }

    /// `input::NAME` of input `i`.
    fn inp(&self, i: usize) -> TokenStream {
        self.index("input", &self.spec.inputs[i].name)
    }

    fn target(&self, t: Target) -> TokenStream {
        let s = self.spec;
        let st = |i: usize| self.index("state", &s.states[i].name);
        let inp = |i: usize| self.index("input", &s.inputs[i].name);
        let out = |i: usize| self.index("output", &s.outputs[i].name);
        let con = |i: usize| self.index("constraint", &s.constraints[i].name);
        let meas = |i: usize| {
            let name = s
                .estimation
                .as_ref()
                .and_then(|e| e.measurements.get(i))
                .map_or("", |m| m.name.as_str());
            self.index("measurement", name)
        };
        match t {
            Target::Xdot(i) => {
                let (a, i) = (self.a("xdot"), st(i));
                quote!(#a[#i])
            }
            Target::Jx(i, j) => {
                let (a, i, j) = (self.a("jx"), st(i), st(j));
                quote!(#a[#i][#j])
            }
            Target::Ju(i, j) => {
                let (a, i, j) = (self.a("ju"), st(i), inp(j));
                quote!(#a[#i][#j])
            }
            Target::Y(i) => {
                let (a, i) = (self.a("y"), out(i));
                quote!(#a[#i])
            }
            Target::Jy(i, j) => {
                let (a, i, j) = (self.a("jy"), out(i), st(j));
                quote!(#a[#i][#j])
            }
            Target::H(i) => {
                let (a, i) = (self.a("h"), con(i));
                quote!(#a[#i])
            }
            Target::Jh(i, j) => {
                let (a, i, j) = (self.a("jh"), con(i), st(j));
                quote!(#a[#i][#j])
            }
            Target::Ydot(i) => {
                let (a, i) = (self.a("ydot"), out(i));
                quote!(#a[#i])
            }
            Target::GuardOperand(_) => unreachable!("guard operands are not assigned"),
            Target::Fzz(..) | Target::Yxx(..) | Target::Hxx(..) => {
                unreachable!("second derivatives are contracted, not assigned")
            }
            Target::Z(i) => {
                let (a, i) = (self.a("z"), meas(i));
                quote!(#a[#i])
            }
            Target::Jz(i, j) => {
                let (a, i, j) = (self.a("jz"), meas(i), st(j));
                quote!(#a[#i][#j])
            }
            Target::Sz(i) => {
                let (a, i) = (self.a("sz"), meas(i));
                quote!(#a[#i])
            }
            Target::Sq(i) => {
                let (a, i) = (self.a("sq"), st(i));
                quote!(#a[#i])
            }
        }
    }

    /// The argument ident for the output array `name` of `kernel`, `_`-prefixed when the
    /// kernel writes nothing into it (no rows, or a Jacobian without structural non-zeros).
    fn out_arg(&self, kernel: &Kernel, name: &str, is: fn(&Target) -> bool) -> Ident {
        self.arg_used(name, kernel.roots.iter().any(|(t, _)| is(t)))
    }

    /// The body of a kernel that assigns its roots.
    fn assigning_body(&self, kernel: &Kernel) -> (TokenStream, Reads) {
        let body = self.body(kernel);
        let mut ts = body.stmts;
        for ((t, _), e) in kernel.roots.iter().zip(body.roots) {
            let t = self.target(*t);
            ts.extend(quote!(#t = #e;));
        }
        (ts, body.reads)
    }

    /// The inert states: those no derivative depends on, i.e. whose column of `∂f/∂x` is
    /// structurally zero (`Model::INERT_STATES`; the tangent, fused and Hessian kernels skip
    /// their columns).
    fn inert_states(&self) -> Vec<bool> {
        inert_states(self.low, self.spec.states.len())
    }

    /// Whether some spec name (state, input, parameter, `let` or output) starts with `pre`: the
    /// emitters pick their local-variable prefixes so that they never shadow a spec name.
    fn name_taken(&self, pre: &str) -> bool {
        self.spec_names().any(|n| n.starts_with(pre))
    }

    /// Whether `name` is a spec name (state, input, parameter, `let` or output).
    fn spec_name(&self, name: &str) -> bool {
        self.spec_names().any(|n| n == name)
    }

    /// The names a kernel body can bind: states, inputs, parameters, `let`s and outputs.
    fn spec_names(&self) -> impl Iterator<Item = &String> {
        let s = self.spec;
        s.states
            .iter()
            .map(|v| &v.name)
            .chain(s.inputs.iter().map(|v| &v.name))
            .chain(s.params.iter().map(|v| &v.name))
            .chain(s.lets.iter().map(|v| &v.name))
            .chain(s.outputs.iter().map(|v| &v.name))
    }
}
