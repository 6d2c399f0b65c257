//! Hard linear input constraints: a `constraint` whose expression uses inputs (directly or
//! through lets) and otherwise only constants is validated into `ModelSpec::input_constraints`
//! as `lo <= a · u <= hi`, with any constant offset moved into the bounds.

use tsov_model_spec::parse_str;

fn spec(constraints: &str) -> String {
    format!(
        "model m;\nconst k = 0.5;\nstate x;\nstate v;\ninput a in 0.0..=1.0;\ninput b in -1.0..=1.0;\n\
         let half_b = k * b;\nder x = v;\nder v = a + b;\noutput e = x;\n{constraints}\n\
         horizon {{ N = 4, dt = 0.1, Tc = 2, integrator = rk4, substeps = 1 }}\n\
         mode t {{ outputs {{ e: 1.0 }} }}\ncontroller c {{ modes t; }}\n"
    )
}

#[test]
fn coefficients_offsets_and_bounds() {
    let s = parse_str(
        &spec(
            "constraint p: a - half_b >= 0.0;\n\
             constraint q: 0.0 <= (a + 2.0 * b - 1.0) / 4.0 + 0.25 <= 1.0;\n\
             constraint path: x <= 3.0;\n\
             constraint r: 2.0 >= -b;",
        ),
        "m.nmpc",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        s.constraints.len(),
        1,
        "the state constraint stays a path constraint"
    );
    assert_eq!(s.constraints[0].name, "path");
    let got: Vec<(&str, Vec<f64>, f64, f64)> = s
        .input_constraints
        .iter()
        .map(|c| (c.name.as_str(), c.coeffs.clone(), c.lo, c.hi))
        .collect();
    assert_eq!(
        got,
        vec![
            ("p", vec![1.0, -0.5], 0.0, f64::INFINITY),
            // (a + 2b − 1)/4 + 1/4 = a/4 + b/2: the offset −1/4 + 1/4 = 0 moves into the bounds.
            ("q", vec![0.25, 0.5], 0.0, 1.0),
            ("r", vec![0.0, -1.0], f64::NEG_INFINITY, 2.0),
        ]
    );
}

#[test]
fn offset_moves_into_the_bounds() {
    let s = parse_str(&spec("constraint p: a + 0.25 <= 1.0;"), "m.nmpc")
        .unwrap_or_else(|e| panic!("{e}"));
    let c = &s.input_constraints[0];
    assert_eq!(
        (c.coeffs.clone(), c.lo, c.hi),
        (vec![1.0, 0.0], f64::NEG_INFINITY, 0.75)
    );
}

#[test]
fn path_and_input_constraints_share_one_namespace() {
    let e = parse_str(
        &spec("constraint p: x <= 3.0;\nconstraint p: a >= 0.0;"),
        "m.nmpc",
    )
    .err()
    .map(|e| e.to_string())
    .unwrap_or_default();
    assert!(e.contains("duplicate constraint `p`"), "{e}");
}
