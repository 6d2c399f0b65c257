//! The validated model: every name resolved to an index, every expression typed, every
//! dimension known. This is the contract between the front end (parse + validate), the
//! interpreter (`eval`) and the compiler (`tsov-codegen`).
//!
//! Invariants (established by `validate`, relied on downstream):
//! - `lets` are in dependency order: `Expr::Let(i)` inside `lets[j].expr` implies `i < j`;
//!   lets never use outputs. Outputs, constraints and guards may use any let and any output
//!   (`Expr::Output`); the output graph is acyclic (an output that depends on itself is a
//!   spec error), so recursive evaluation with a memo terminates.
//! - `Expr::Let`, `Expr::Const`, `Expr::Param`, `Expr::State`, `Expr::Input` indices are in
//!   range; constants are finite; `lo <= hi` for every bound.
//! - `consts[i].value` is the folded value of `consts[i].expr` (constants may refer only to
//!   earlier constants).
//! - output and constraint expressions do not use inputs (they are functions of x and p).
//! - input constraints are linear in the inputs with constant coefficients (`coeffs.len()`
//!   equals the number of inputs, every coefficient finite, not all zero), and the safe input
//!   (the point of the input box nearest zero) satisfies every one of them.

/// A source position (1-based line, 1-based column, in file `file`), kept for messages and
/// generated docs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Pos {
    /// The file: 0 for the spec itself, then the files it includes, in the order they were
    /// read (the index into [`crate::LoadedSpec::sources`]).
    pub file: usize,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
}

/// A validated spec.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelSpec {
    /// `model NAME;` — also the generated module name.
    pub name: String,
    /// Doc comment of the model (`///` lines before `model`).
    pub doc: String,
    /// Named constants, in declaration order.
    pub consts: Vec<Const>,
    /// Runtime parameters with defaults, in declaration order.
    pub params: Vec<Param>,
    /// States with their derivative expressions, in declaration order.
    pub states: Vec<State>,
    /// Inputs with bounds, in declaration order.
    pub inputs: Vec<Input>,
    /// Named intermediate expressions, in dependency order.
    pub lets: Vec<Let>,
    /// Named outputs (error states the cost weighs).
    pub outputs: Vec<Output>,
    /// Path constraints `lo <= expr <= hi`.
    pub constraints: Vec<Constraint>,
    /// Hard linear input constraints `lo <= a · u <= hi` (constraints whose expression depends
    /// on inputs only), enforced on every free move.
    pub input_constraints: Vec<InputConstraint>,
    /// Prediction horizon and integrator.
    pub horizon: Horizon,
    /// Cost modes.
    pub modes: Vec<Mode>,
    /// Controllers: each a set of modes with switches between them.
    pub controllers: Vec<ControllerSpec>,
    /// Target parameters `(x, y)` when the spec declares `target X_T, Y_T;`.
    pub target: Option<(usize, usize)>,
    /// The estimation model (`measure` and `process_noise` items), when the spec has a
    /// `measure` item.
    pub estimation: Option<Estimation>,
}

/// The estimation model: what the sensors measure and how noisy the process and the
/// measurements are. Noise levels are expressions of consts and params (never of states).
#[derive(Clone, Debug, PartialEq)]
pub struct Estimation {
    /// The measurements, in declaration order.
    pub measurements: Vec<Measurement>,
    /// The process-noise intensity of each state (a standard deviation per square root of
    /// a second: a state's random walk over `dt` has variance `sigma^2 dt`); `Num(0)` for a
    /// state `process_noise` does not list.
    pub process_noise: Vec<Expr>,
}

/// `measure NAME [= expr], noise = sigma [, angle];`
#[derive(Clone, Debug, PartialEq)]
pub struct Measurement {
    /// Name.
    pub name: String,
    /// The measured expression `z(x, p)` (no inputs).
    pub expr: Expr,
    /// The standard deviation of its noise (consts and params only).
    pub noise: Expr,
    /// An angle: its innovation is wrapped to `(-pi, pi]`.
    pub angle: bool,
    /// Doc comment.
    pub doc: String,
    /// Position of the name.
    pub pos: Pos,
}

/// `const NAME = expr;`
#[derive(Clone, Debug, PartialEq)]
pub struct Const {
    /// Name.
    pub name: String,
    /// The expression as written (only `Num`, `Const` and operators/functions).
    pub expr: Expr,
    /// Its folded, finite value.
    pub value: f64,
    /// Doc comment.
    pub doc: String,
    /// Where it is declared.
    pub pos: Pos,
}

/// `param NAME = default;`
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// Name.
    pub name: String,
    /// Default value (finite).
    pub default: f64,
    /// Doc comment.
    pub doc: String,
    /// Where it is declared.
    pub pos: Pos,
}

/// `state NAME;` plus its `der NAME = expr;`
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// Name.
    pub name: String,
    /// Time derivative (may use states, inputs, params, consts, lets).
    pub der: Expr,
    /// Doc comment.
    pub doc: String,
    /// Where it is declared.
    pub pos: Pos,
}

/// `input NAME in lo..=hi;`
#[derive(Clone, Debug, PartialEq)]
pub struct Input {
    /// Name.
    pub name: String,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Doc comment.
    pub doc: String,
    /// Where it is declared.
    pub pos: Pos,
}

/// `let NAME = expr;`
#[derive(Clone, Debug, PartialEq)]
pub struct Let {
    /// Name.
    pub name: String,
    /// Expression.
    pub expr: Expr,
    /// Doc comment.
    pub doc: String,
    /// Where it is declared.
    pub pos: Pos,
}

/// `output NAME = expr;`
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    /// Name.
    pub name: String,
    /// Expression of states, params, consts, lets and other outputs.
    pub expr: Expr,
    /// Doc comment.
    pub doc: String,
    /// Where it is declared.
    pub pos: Pos,
}

/// `constraint NAME: lo <= expr <= hi [soft(l1, l2)];`
#[derive(Clone, Debug, PartialEq)]
pub struct Constraint {
    /// Name.
    pub name: String,
    /// Expression of states, params, consts, lets and outputs.
    pub expr: Expr,
    /// Lower bound (`-inf` when absent).
    pub lo: f64,
    /// Upper bound (`+inf` when absent).
    pub hi: f64,
    /// Soft penalty `(l1, l2)` on the violation, or `None` for hard.
    pub soft: Option<(f64, f64)>,
    /// Doc comment.
    pub doc: String,
    /// Where it is declared.
    pub pos: Pos,
}

/// A `constraint` whose expression depends only on inputs and constants, validated to be
/// linear in the inputs: `lo <= Σ_j coeffs[j] u_j <= hi`, always hard. The solvers enforce it
/// exactly on every free move, and every input the controller returns satisfies it.
#[derive(Clone, Debug, PartialEq)]
pub struct InputConstraint {
    /// Name.
    pub name: String,
    /// Coefficient of each input (one per input, in declaration order); any constant offset
    /// of the written expression is moved into the bounds.
    pub coeffs: Vec<f64>,
    /// Lower bound (`-inf` when absent).
    pub lo: f64,
    /// Upper bound (`+inf` when absent).
    pub hi: f64,
    /// Doc comment.
    pub doc: String,
    /// Where it is declared.
    pub pos: Pos,
}

/// The integrator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IntegratorKind {
    /// Classical RK4.
    Rk4,
}

/// `horizon { N = 15, dt = 1.0, Tc = 5, integrator = rk4, substeps = 10 }`
#[derive(Clone, Debug, PartialEq)]
pub struct Horizon {
    /// Prediction intervals.
    pub n: usize,
    /// Interval length (s), also the control period.
    pub dt: f64,
    /// Free control moves (`1 <= tc <= n`).
    pub tc: usize,
    /// Integrator.
    pub integrator: IntegratorKind,
    /// Substeps per interval (`>= 1`).
    pub substeps: usize,
}

/// A cost weight: a number, a constant or a parameter (weights are runtime-tunable).
#[derive(Clone, Debug, PartialEq)]
pub enum Weight {
    /// A literal or folded constant.
    Value(f64),
    /// A runtime parameter (index into `params`).
    Param(usize),
}

/// `mode NAME { outputs { V_e: 100, ... } inputs { u1: 0.01, ... } terminal { ... } }`
/// Unnamed outputs/inputs have weight 0.
#[derive(Clone, Debug, PartialEq)]
pub struct Mode {
    /// Name.
    pub name: String,
    /// Stage weights on outputs, `(output index, weight)`, sorted by index.
    pub output_weights: Vec<(usize, Weight)>,
    /// Weights on inputs, `(input index, weight)`, sorted by index.
    pub input_weights: Vec<(usize, Weight)>,
    /// Terminal weights on outputs (added at k = N), sorted by index.
    pub terminal_weights: Vec<(usize, Weight)>,
    /// Doc comment.
    pub doc: String,
    /// Where it is declared.
    pub pos: Pos,
}

/// `switch FROM -> TO when GUARD [latch];` inside a controller.
#[derive(Clone, Debug, PartialEq)]
pub struct Switch {
    /// Mode index switched from.
    pub from: usize,
    /// Mode index switched to.
    pub to: usize,
    /// Boolean guard over states, params, consts, lets and outputs (`Expr::Output` allowed
    /// here only).
    pub guard: Guard,
    /// Once switched, stay (Algorithm 1 read literally). Without `latch`, the controller
    /// returns to `from` when the guard no longer holds.
    pub latch: bool,
    /// Where it is declared.
    pub pos: Pos,
}

/// `controller NAME { modes: a, b; initial: a; switch ...; }`
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSpec {
    /// Name.
    pub name: String,
    /// Mode indices this controller uses.
    pub modes: Vec<usize>,
    /// Initial mode index.
    pub initial: usize,
    /// Switches, evaluated in order; the first whose guard fires wins.
    pub switches: Vec<Switch>,
    /// Doc comment.
    pub doc: String,
    /// Where it is declared.
    pub pos: Pos,
}

/// A boolean guard.
#[derive(Clone, Debug, PartialEq)]
pub enum Guard {
    /// `lhs OP rhs`.
    Cmp(CmpOp, Expr, Expr),
    /// `a && b`.
    And(Box<Guard>, Box<Guard>),
    /// `a || b`.
    Or(Box<Guard>, Box<Guard>),
    /// `!a`.
    Not(Box<Guard>),
}

/// Comparison operator in a guard.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CmpOp {
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
}

/// Unary operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum UnOp {
    /// `-a`
    Neg,
}

/// Binary operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinOp {
    /// `a + b`
    Add,
    /// `a - b`
    Sub,
    /// `a * b`
    Mul,
    /// `a / b`
    Div,
}

/// Built-in functions. Arity is fixed per function (see `Func::arity`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Func {
    /// `sqrt(a)`
    Sqrt,
    /// `exp(a)`
    Exp,
    /// `ln(a)`
    Ln,
    /// `sin(a)`
    Sin,
    /// `cos(a)`
    Cos,
    /// `tan(a)`
    Tan,
    /// `tanh(a)`
    Tanh,
    /// `atan(a)`
    Atan,
    /// `atan2(y, x)`
    Atan2,
    /// `hypot(a, b)`
    Hypot,
    /// `abs(a)`
    Abs,
    /// `min(a, b)`
    Min,
    /// `max(a, b)`
    Max,
    /// `powi(a, n)` with an integer literal `n` (stored in `Expr::Powi`, listed for names).
    Powi,
    /// `sign(a)`: -1, 0, 1.
    Sign,
    /// `wrap(a)`: angle wrapped to (−π, π], `atan2(sin a, cos a)`.
    Wrap,
}

impl Func {
    /// The spec-language name.
    pub fn name(self) -> &'static str {
        match self {
            Func::Sqrt => "sqrt",
            Func::Exp => "exp",
            Func::Ln => "ln",
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Tanh => "tanh",
            Func::Atan => "atan",
            Func::Atan2 => "atan2",
            Func::Hypot => "hypot",
            Func::Abs => "abs",
            Func::Min => "min",
            Func::Max => "max",
            Func::Powi => "powi",
            Func::Sign => "sign",
            Func::Wrap => "wrap",
        }
    }

    /// Number of arguments.
    pub fn arity(self) -> usize {
        match self {
            Func::Atan2 | Func::Hypot | Func::Min | Func::Max | Func::Powi => 2,
            _ => 1,
        }
    }

    /// Every function, for lookups and did-you-mean suggestions.
    pub const ALL: [Func; 16] = [
        Func::Sqrt,
        Func::Exp,
        Func::Ln,
        Func::Sin,
        Func::Cos,
        Func::Tan,
        Func::Tanh,
        Func::Atan,
        Func::Atan2,
        Func::Hypot,
        Func::Abs,
        Func::Min,
        Func::Max,
        Func::Powi,
        Func::Sign,
        Func::Wrap,
    ];
}

/// A resolved expression.
#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    /// A literal.
    Num(f64),
    /// A named constant (index into `consts`).
    Const(usize),
    /// A runtime parameter (index into `params`).
    Param(usize),
    /// A state (index into `states`).
    State(usize),
    /// An input (index into `inputs`).
    Input(usize),
    /// A named intermediate (index into `lets`).
    Let(usize),
    /// An output (index into `outputs`); in outputs, constraints and guards only.
    Output(usize),
    /// `-a`
    Unary(UnOp, Box<Expr>),
    /// `a OP b`
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// `f(args)` for every function except `powi`.
    Call(Func, Vec<Expr>),
    /// `powi(a, n)`.
    Powi(Box<Expr>, i32),
}
