//! Random specs from the spec grammar: mostly valid structure with random expressions,
//! extreme numbers and the occasional wrong name, arity or limit.

use crate::rng::Rng;

const FUNCS1: [&str; 11] = [
    "sqrt", "exp", "ln", "sin", "cos", "tan", "tanh", "atan", "abs", "sign", "wrap",
];
const FUNCS2: [&str; 4] = ["atan2", "hypot", "min", "max"];
const NUMBERS: [&str; 16] = [
    "0.0",
    "1.0",
    "2.5",
    "0.001",
    "1e-3",
    "1e300",
    "1e-300",
    "1e400",
    "1e-400",
    "3",
    "0",
    "1000.0",
    "-1.0",
    "pi",
    "0.5",
    "123456789012345678901234567890",
];

/// The names an expression may use.
struct Names {
    consts: Vec<String>,
    params: Vec<String>,
    states: Vec<String>,
    inputs: Vec<String>,
    lets: Vec<String>,
}

impl Names {
    fn any(&self, rng: &mut Rng, inputs: bool) -> String {
        let mut pool: Vec<&String> = Vec::new();
        pool.extend(&self.consts);
        pool.extend(&self.params);
        pool.extend(&self.states);
        pool.extend(&self.lets);
        if inputs {
            pool.extend(&self.inputs);
        }
        if pool.is_empty() || rng.one_in(40) {
            return "undefined_name".to_string();
        }
        pool[rng.below(pool.len())].clone()
    }
}

/// A random expression of depth at most `depth`.
fn expr(rng: &mut Rng, names: &Names, depth: usize, inputs: bool) -> String {
    if depth == 0 || rng.one_in(3) {
        return if rng.one_in(2) {
            rng.pick(&NUMBERS).to_string()
        } else {
            names.any(rng, inputs)
        };
    }
    let d = depth - 1;
    match rng.below(7) {
        0 => format!("-{}", expr(rng, names, d, inputs)),
        1 => format!("({})", expr(rng, names, d, inputs)),
        2 => format!("{}({})", rng.pick(&FUNCS1), expr(rng, names, d, inputs)),
        3 => format!(
            "{}({}, {})",
            rng.pick(&FUNCS2),
            expr(rng, names, d, inputs),
            expr(rng, names, d, inputs)
        ),
        4 => format!(
            "powi({}, {})",
            expr(rng, names, d, inputs),
            rng.below(9) as i64 - 4
        ),
        _ => format!(
            "{} {} {}",
            expr(rng, names, d, inputs),
            rng.pick(&["+", "-", "*", "/"]),
            expr(rng, names, d, inputs)
        ),
    }
}

/// A random spec text.
pub fn spec(rng: &mut Rng) -> String {
    let nx = 1 + rng.below(4);
    let nu = 1 + rng.below(2);
    let np = rng.below(3);
    let nc = rng.below(2);
    let nl = rng.below(3);
    let names = Names {
        consts: (0..nc).map(|i| format!("c{i}")).collect(),
        params: (0..np).map(|i| format!("p{i}")).collect(),
        states: (0..nx).map(|i| format!("x{i}")).collect(),
        inputs: (0..nu).map(|i| format!("u{i}")).collect(),
        lets: Vec::new(),
    };
    let mut s = String::from("//! A generated spec.\n/// Its doc.\nmodel fuzzed;\n");
    for c in &names.consts {
        let e = expr(
            rng,
            &Names {
                consts: Vec::new(),
                ..empty()
            },
            2,
            false,
        );
        s.push_str(&format!("const {c} = {e};\n"));
    }
    for p in &names.params {
        s.push_str(&format!("param {p} = {};\n", rng.pick(&NUMBERS)));
    }
    for x in &names.states {
        if rng.one_in(3) {
            s.push_str(&format!("state {x} in -10.0..=10.0;\n"));
        } else {
            s.push_str(&format!("state {x};\n"));
        }
    }
    for u in &names.inputs {
        s.push_str(&format!("input {u} in -1.0..=1.0;\n"));
    }
    let mut names = names;
    for i in 0..nl {
        let e = expr(rng, &names, 3, true);
        s.push_str(&format!("let l{i} = {e};\n"));
        names.lets.push(format!("l{i}"));
    }
    for x in names.states.clone() {
        let e = expr(rng, &names, 4, true);
        s.push_str(&format!("der {x} = {e};\n"));
    }
    let no_lets = Names {
        lets: Vec::new(),
        consts: names.consts.clone(),
        params: names.params.clone(),
        states: names.states.clone(),
        inputs: Vec::new(),
    };
    s.push_str(&format!("output e0 = {};\n", expr(rng, &no_lets, 3, false)));
    if rng.one_in(3) {
        s.push_str(&format!(
            "constraint k: -5.0 <= {} <= 5.0;\n",
            expr(rng, &no_lets, 2, false)
        ));
    }
    let n = *rng.pick(&["1", "5", "10", "20", "1000", "1e6", "0"]);
    let sub = *rng.pick(&["1", "2", "4", "100", "1000000"]);
    s.push_str(&format!(
        "horizon {{ N = {n}, dt = {}, Tc = {}, integrator = rk4, substeps = {sub} }}\n",
        rng.pick(&["0.1", "0.05", "1e-9", "0.0"]),
        rng.pick(&["1", "2", "3"])
    ));
    let w = rng.pick(&["1.0", "10.0", "0.0", "-1.0"]);
    s.push_str(&format!(
        "mode track {{ outputs {{ e0: {w} }} inputs {{ {}: 0.1 }} }}\n",
        names.inputs[0]
    ));
    s.push_str("controller main { modes track; }\n");
    s
}

fn empty() -> Names {
    Names {
        consts: Vec::new(),
        params: Vec::new(),
        states: Vec::new(),
        inputs: Vec::new(),
        lets: Vec::new(),
    }
}
