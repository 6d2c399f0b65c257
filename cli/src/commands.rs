//! The commands other than `gen`, `bench` and `sweep`: argument types, parsing functions and
//! their handlers.

use std::fmt;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use serde_json::{Value, json};
use tsov_fish::WaterCurrent;
use tsov_fish::experiments::{PlantKind, SweepConfig};
use tsov_fish::nmpc::{self, ALL_CONTROLLERS, Config, workspace_root};
use tsov_reference::spec_ocp::SpecOcp;
use tsov_runtime::{Controller, Model};

use crate::args::{self, Low, MAX_COORDINATE, MAX_CURRENT_MPS, MAX_DURATION_S, shown};
use crate::faults::{FaultArgs, commit_out, prepare_out};

/// A command's failure: bad arguments (exit code 2) or a run that failed (exit code 1).
#[derive(Debug)]
pub enum CliError {
    /// The arguments are wrong; the message says which and why.
    Usage(String),
    /// The command ran and failed.
    Run(String),
}

impl CliError {
    /// The process exit code.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Usage(_) => 2,
            CliError::Run(_) => 1,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Usage(m) | CliError::Run(m) => f.write_str(m),
        }
    }
}

pub(crate) fn run_err(e: impl fmt::Display) -> CliError {
    CliError::Run(e.to_string())
}

pub(crate) fn usage(e: impl fmt::Display) -> CliError {
    CliError::Usage(e.to_string())
}

/// Parses `a,b,c` into exactly `n` finite numbers of magnitude at most [`MAX_COORDINATE`],
/// naming the option in every message.
pub fn parse_list(option: &str, text: &str, n: usize) -> Result<Vec<f64>, CliError> {
    let count = text.split(',').count();
    if count != n {
        let expected = if n == 1 {
            "1 number".to_owned()
        } else {
            format!("{n} comma-separated numbers")
        };
        return Err(CliError::Usage(format!(
            "{option}: expected {expected}, got {count} in `{}`",
            shown(text)
        )));
    }
    text.split(',')
        .map(str::trim)
        .enumerate()
        .map(|(i, p)| {
            let item = |what: &str| {
                CliError::Usage(format!("{option}: item {} `{}` {what}", i + 1, shown(p)))
            };
            let v: f64 = p.parse().map_err(|_| item("is not a number"))?;
            if !v.is_finite() {
                Err(item("is not finite"))
            } else if v.abs() > MAX_COORDINATE {
                Err(item(&format!("is beyond ±{MAX_COORDINATE:e}")))
            } else {
                Ok(v)
            }
        })
        .collect()
}

fn array<const K: usize>(option: &str, text: &str) -> Result<[f64; K], CliError> {
    let v = parse_list(option, text, K)?;
    let mut out = [0.0; K];
    out.copy_from_slice(&v);
    Ok(out)
}

/// Which solver answers `solve` and `eval`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SolverKind {
    /// The generated, allocation-free controller.
    Generated,
    /// The reference solver (interpreter, dual numbers, clarabel).
    Reference,
}

/// `--config paper|default|beat`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ConfigArg {
    /// The paper-faithful problem.
    Paper,
    /// The configuration a user gets without asking.
    Default,
    /// The default TSOV predicting with the whole-scaled periodic tail-beat model (for
    /// `--plant periodic-whole`).
    Beat,
}

impl From<ConfigArg> for Config {
    fn from(c: ConfigArg) -> Self {
        match c {
            ConfigArg::Paper => Config::Paper,
            ConfigArg::Default => Config::Default,
            ConfigArg::Beat => Config::Beat,
        }
    }
}

/// `--estimator ekf|none`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum EstimatorArg {
    /// The controller sees the measured state.
    #[default]
    None,
    /// The generated EKF of `fish/specs/robotic_fish_ekf.nmpc` estimates the state and the
    /// water current from the measured position and heading only.
    Ekf,
}

impl From<EstimatorArg> for tsov_fish::ekf::EstimatorKind {
    fn from(e: EstimatorArg) -> Self {
        match e {
            EstimatorArg::None => tsov_fish::ekf::EstimatorKind::None,
            EstimatorArg::Ekf => tsov_fish::ekf::EstimatorKind::Ekf,
        }
    }
}

/// `--plant averaged|periodic|periodic-whole`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PlantArg {
    /// The averaged model (1) + (4), RK4 at 0.01 s.
    Averaged,
    /// The periodic tail-beat model (3): its own oscillation, the beat means scaled to (4).
    #[value(alias = "periodic-mean")]
    Periodic,
    /// The periodic tail-beat model (3) with the whole tail forces scaled (a stress test).
    PeriodicWhole,
}

impl From<PlantArg> for PlantKind {
    fn from(p: PlantArg) -> Self {
        match p {
            PlantArg::Averaged => PlantKind::Averaged,
            PlantArg::Periodic => PlantKind::Periodic,
            PlantArg::PeriodicWhole => PlantKind::PeriodicWhole,
        }
    }
}

/// Arguments shared by `solve` and `eval`.
#[derive(Args, Debug)]
pub struct ProblemArgs {
    /// Measured state, one number per state of the spec in declaration order (the fish:
    /// `X,Y,psi,u,v,omega`).
    #[arg(long, allow_hyphen_values = true)]
    pub state: String,
    /// Target: one number per target parameter the spec declares (`tsov check SPEC` lists
    /// them; the fish: `XT,YT`). Required for the fish; with `--spec`, default: the
    /// parameters' defaults.
    #[arg(long, allow_hyphen_values = true)]
    pub target: Option<String>,
    /// Path of a spec file (`.nmpc`) to solve instead of the fish: any model, through the
    /// reference solver (the spec interpreter with dual-number derivatives) unless
    /// `--solver generated` names a spec compiled into this binary (the fish specs, matched
    /// by model name and text).
    #[arg(long, value_name = "FILE")]
    pub spec: Option<PathBuf>,
    /// Fish problem configuration (default `default`; not with `--spec`, whose file is the
    /// configuration).
    #[arg(long, value_enum)]
    pub config: Option<ConfigArg>,
    /// Controller of the spec whose supervisor picks the mode when `--mode` is absent
    /// (default: `tsov` for the fish, the spec's first controller with `--spec`).
    #[arg(long)]
    pub controller: Option<String>,
    /// Force a mode (`stage1`, `stage2`, `hov`, ...); default: the supervisor's choice at the
    /// state, starting from the controller's initial mode.
    #[arg(long)]
    pub mode: Option<String>,
    /// Solver (default: `generated` for the fish, `reference` with `--spec`).
    #[arg(long, value_enum)]
    pub solver: Option<SolverKind>,
    /// Override a spec parameter, `NAME=VALUE` (repeatable; applied after `--target`).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// Print JSON (the default output is JSON too; the flag is accepted for scripts).
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `tsov solve`.
#[derive(Args, Debug)]
pub struct SolveArgs {
    #[command(flatten)]
    pub problem: ProblemArgs,
    /// Initial guess of the free moves `u1_0,u2_0,...` (default: every move at the input
    /// nearest zero); for multi-start studies of local optima.
    #[arg(long, allow_hyphen_values = true)]
    pub init: Option<String>,
}

/// Arguments of `tsov eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    #[command(flatten)]
    pub problem: ProblemArgs,
    /// The free moves `u1_0,u2_0,...,u1_4,u2_4`.
    #[arg(long, allow_hyphen_values = true)]
    pub controls: String,
}

/// Arguments of `tsov sim`.
#[derive(Args, Debug)]
pub struct SimArgs {
    /// The fish: `tsov`, `hov`, `vov`, `pe`, `pcpe` or `hov-pid`; with `--spec`: a controller
    /// of the spec (default: `tsov` for the fish, the spec's first controller with `--spec`).
    #[arg(long)]
    pub controller: Option<String>,
    /// Target: the fish's `X,Y` (required for the fish); with `--spec`, one number per target
    /// parameter of the spec (default: their defaults).
    #[arg(long, allow_hyphen_values = true)]
    pub target: Option<String>,
    /// Path of a spec file (`.nmpc`): run a closed loop of that model instead of the fish. The
    /// plant is the spec's own ODE integrated by classical RK4 with 10 times the spec's
    /// substeps per control period (the input held over each period of `dt`); the controller
    /// is the reference solver (the spec interpreter with dual-number derivatives), or with
    /// `--solver generated` the generated controller of a spec compiled into this binary.
    #[arg(long, value_name = "FILE")]
    pub spec: Option<PathBuf>,
    /// With `--spec`: the initial state, one number per state (default: all zero).
    #[arg(long, allow_hyphen_values = true, requires = "spec")]
    pub state: Option<String>,
    /// With `--spec`: the solver in the loop (default `reference`).
    #[arg(long, value_enum, requires = "spec")]
    pub solver: Option<SolverKind>,
    /// The fish: start pose `X,Y,psi` (at rest; default `0,0,0`).
    #[arg(long, allow_hyphen_values = true)]
    pub start: Option<String>,
    /// The fish: problem configuration of the NMPC controllers (default `default`).
    #[arg(long, value_enum)]
    pub config: Option<ConfigArg>,
    /// The fish: plant (default `averaged`).
    #[arg(long, value_enum)]
    pub plant: Option<PlantArg>,
    /// Simulated time, in (0, 86400] s; default 100 for the fish, five prediction horizons
    /// (`5 N dt`) with `--spec`.
    #[arg(long, allow_hyphen_values = true,
          value_parser = args::real(0.0, Low::Open, MAX_DURATION_S, "s"))]
    pub duration: Option<f64>,
    /// The fish: plant-side faults.
    #[command(flatten)]
    pub faults: FaultArgs,
    /// The fish: constant water current `VX,VY`, each in [−10, 10] m/s.
    #[arg(long, allow_hyphen_values = true)]
    pub current: Option<String>,
    /// The fish: seed of the run's random draws (noise, drops, mismatch; default 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// The fish: the state estimator between the measurement and the controller (default
    /// `none`). `ekf` measures position and heading only.
    #[arg(long, value_enum)]
    pub estimator: Option<EstimatorArg>,
    /// Write the record, the trajectory CSV (and for the fish the figures) and `run.json`
    /// into this directory (absent, empty, or with --force an earlier tsov run's).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace an earlier tsov run's output directory.
    #[arg(long)]
    pub force: bool,
    /// Print the run's record as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Override a spec parameter, `NAME=VALUE` (repeatable; for tuning experiments).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
}

/// Arguments of `tsov paper`.
#[derive(Args, Debug)]
pub struct PaperArgs {
    /// Refused: this command is specific to the robotic fish study (a clear message instead
    /// of clap's "unexpected argument").
    #[arg(long, hide = true, value_name = "FILE")]
    pub spec: Option<PathBuf>,
    /// Output directory (absent, empty, or with --force an earlier tsov run's).
    #[arg(long, default_value = "out/paper")]
    pub out: PathBuf,
    /// Replace an earlier tsov run's output directory.
    #[arg(long)]
    pub force: bool,
    /// Problem configuration of the NMPC controllers.
    #[arg(long, value_enum, default_value = "paper")]
    pub config: ConfigArg,
    /// Simulated time per run, in (0, 86400] s.
    #[arg(long, allow_negative_numbers = true, default_value_t = 100.0,
          value_parser = args::real(0.0, Low::Open, MAX_DURATION_S, "s"))]
    pub duration: f64,
    /// Cases of the random sweep in the paper-vs-default comparison section, 0 to 10000
    /// (0: no section).
    #[arg(long, allow_negative_numbers = true, default_value_t = 40,
          value_parser = args::count(0, 10_000))]
    pub compare_cases: usize,
    /// Seed of that sweep.
    #[arg(long, default_value_t = 1)]
    pub compare_seed: u64,
    /// The state estimator in front of the NMPC controllers (the HOV-PID baseline always
    /// sees the measurement). `ekf` measures position and heading only.
    #[arg(long, value_enum, default_value = "none")]
    pub estimator: EstimatorArg,
    /// Measurement-noise standard deviation of the paper's runs, in [0, 10] (m on the
    /// position, rad on the heading; the velocities get a tenth).
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0, value_name = "SIGMA",
          value_parser = args::real(0.0, Low::Closed, tsov_fish::faults::MAX_NOISE, "m"))]
    pub noise: f64,
}

/// Arguments of `tsov deploy`.
#[derive(Args, Debug)]
pub struct DeployArgs {
    /// Refused: this command is specific to the robotic fish study (a clear message instead
    /// of clap's "unexpected argument").
    #[arg(long, hide = true, value_name = "FILE")]
    pub spec: Option<PathBuf>,
    /// Number of sensors, 1 to 12.
    #[arg(long, allow_negative_numbers = true, default_value_t = 6,
          value_parser = args::count(1, 12))]
    pub sensors: usize,
    /// Seed of the sensor positions and the GA.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output directory (absent, empty, or with --force an earlier tsov run's).
    #[arg(long, default_value = "out/deploy")]
    pub out: PathBuf,
    /// Replace an earlier tsov run's output directory.
    #[arg(long)]
    pub force: bool,
    /// Problem configuration of the TSOV controller.
    #[arg(long, value_enum, default_value = "default")]
    pub config: ConfigArg,
    /// The state estimator in front of the TSOV controller. `ekf` measures position and
    /// heading only.
    #[arg(long, value_enum, default_value = "none")]
    pub estimator: EstimatorArg,
    /// Measurement-noise standard deviation of the mission, in [0, 10] (m on the position,
    /// rad on the heading; the velocities get a tenth).
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0, value_name = "SIGMA",
          value_parser = args::real(0.0, Low::Closed, tsov_fish::faults::MAX_NOISE, "m"))]
    pub noise: f64,
}

/// The state, target and controller of a fish `solve`/`eval` call, checked.
pub(crate) struct Problem {
    /// The measured state.
    pub x0: [f64; 6],
    /// The target `(XT, YT)`.
    pub target: [f64; 2],
    /// The configuration whose spec defines the controller.
    pub config: Config,
    /// The controller whose supervisor picks the mode.
    pub controller: String,
    /// The forced mode, if any.
    pub mode: Option<String>,
    /// `NAME=VALUE` parameter overrides, applied after the target.
    pub params: Vec<(String, f64)>,
}

fn problem(a: &ProblemArgs) -> Result<Problem, CliError> {
    let target = a
        .target
        .as_deref()
        .ok_or_else(|| usage("--target: required for the fish (`XT,YT`)"))?;
    if a.config == Some(ConfigArg::Beat) {
        return Err(CliError::Usage(
            "--config beat: solve and eval take the fish's state of 6, but the beat \
             configuration's state has the tail-beat phase as a 7th entry; use --config \
             default or paper, or --spec fish/specs/robotic_fish_beat.nmpc (sim and sweep fly \
             the beat configuration)"
                .into(),
        ));
    }
    Ok(Problem {
        x0: array::<6>("--state", &a.state)?,
        target: array::<2>("--target", target)?,
        config: a.config.unwrap_or(ConfigArg::Default).into(),
        controller: a.controller.clone().unwrap_or_else(|| "tsov".to_owned()),
        mode: a.mode.clone(),
        params: crate::sweep::parse_params(&a.params)?,
    })
}

/// Whether `p`'s controller comes from the default spec (`robotic_fish_default`).
fn uses_default_spec(p: &Problem) -> bool {
    p.config.spec_path_for(&p.controller) == tsov_generated::robotic_fish_default::SPEC_PATH
}

/// `solve` (with `controls == None`) or `eval` on a generated controller of any spec with
/// the fish's state and input: target set, mode chosen, JSON built.
fn generated_json<
    M,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    const N: usize,
    const TC: usize,
    const NW: usize,
    const NZ: usize,
    const NG: usize,
    const NR: usize,
>(
    mut c: Controller<M, 6, 2, NP, NY, NH, N, TC, NW, NZ, NG, NR>,
    p: &Problem,
    controls: Option<&[f64]>,
    init: Option<&[f64]>,
) -> Result<Value, CliError>
where
    M: Model<6, 2, NP, NY, NH>,
{
    c.set_target_slice(&p.target).map_err(usage)?;
    for (name, v) in &p.params {
        c.set_param_named(name, *v)
            .map_err(|e| usage(format!("--param {name}: {e}")))?;
    }
    match &p.mode {
        Some(m) => c.set_mode_named(m).map_err(|_| {
            usage(format!(
                "--mode: unknown mode `{}` (modes: {})",
                shown(m),
                M::MODE_NAMES.join(", ")
            ))
        })?,
        None => {
            let mode = c
                .model()
                .next_mode(c.controller_index(), c.mode(), &p.x0, c.params());
            c.set_mode(mode).map_err(usage)?;
        }
    }
    let output_names = M::OUTPUT_NAMES.to_vec();
    let trajectory = |c: &Controller<M, 6, 2, NP, NY, NH, N, TC, NW, NZ, NG, NR>| {
        let mut traj = vec![c.inspect().initial_state().to_vec()];
        traj.extend(c.inspect().predicted_states().iter().map(|x| x.to_vec()));
        let mut y0 = [0.0; NY];
        c.model()
            .outputs(c.inspect().initial_state(), c.params(), &mut y0);
        let mut outs = vec![y0.to_vec()];
        outs.extend(c.inspect().predicted_outputs().iter().map(|y| y.to_vec()));
        (traj, outs)
    };
    if let Some(controls) = controls {
        if controls.len() != NW {
            return Err(CliError::Usage(format!(
                "--controls: expected {NW} comma-separated numbers, got {}",
                controls.len()
            )));
        }
        let mut w = [0.0; NW];
        w.copy_from_slice(controls);
        let cost = c.inspect_mut().evaluate(&p.x0, &w);
        let (traj, outs) = trajectory(&c);
        return Ok(json!({
            "solver": "generated",
            "config": p.config.name(),
            "mode": c.mode_name(),
            "controls": controls,
            "cost": cost.total,
            "cost_parts": cost_parts_json(cost.outputs, cost.inputs, cost.soft, cost.terminal),
            "trajectory": traj,
            "outputs": outs,
            "output_names": output_names,
        }));
    }
    if let Some(init) = init {
        if init.len() != NW {
            return Err(CliError::Usage(format!(
                "--init: expected {NW} comma-separated numbers, got {}",
                init.len()
            )));
        }
        let mut w = [0.0; NW];
        w.copy_from_slice(init);
        c.inspect_mut().set_controls(&w);
    }
    let start = Instant::now();
    let info = c.inspect_mut().solve_ocp(&p.x0);
    let solve_us = start.elapsed().as_secs_f64() * 1e6;
    let (traj, outs) = trajectory(&c);
    Ok(json!({
        "solver": "generated",
        "config": p.config.name(),
        "mode": c.mode_name(),
        "controls": c.inspect().controls().to_vec(),
        "cost": info.cost.total,
        "cost_parts": cost_parts_json(info.cost.outputs, info.cost.inputs, info.cost.soft, info.cost.terminal),
        "status": info.status.as_str(),
        "iterations": info.iterations,
        "qp_iterations": info.qp_iterations,
        "res_stat": info.res_stat,
        "solve_us": solve_us,
        "trajectory": traj,
        "outputs": outs,
        "output_names": output_names,
    }))
}

/// [`generated_json`] on the controller `p` names in its configuration.
pub(crate) fn generated_any(
    p: &Problem,
    controls: Option<&[f64]>,
    init: Option<&[f64]>,
) -> Result<Value, CliError> {
    if p.config == Config::Beat && nmpc::DEFAULT_SPEC_CONTROLLERS.contains(&p.controller.as_str()) {
        return Err(usage(
            "--solver generated: `solve` and `eval` of the beat configuration (a state of 7) \
             are available with --solver reference",
        ));
    }
    if uses_default_spec(p) {
        let c = nmpc::build_default(&p.controller).map_err(usage)?;
        generated_json(c, p, controls, init)
    } else {
        let c = nmpc::build_generated(&p.controller, p.config).map_err(usage)?;
        generated_json(c, p, controls, init)
    }
}

/// The reference problem for `p`: the interpreter on the configuration's spec.
fn reference_for(p: &Problem) -> Result<crate::any_spec::RefProblem, CliError> {
    let path = workspace_root().join(p.config.spec_path_for(&p.controller));
    let ocp = SpecOcp::load(&path).map_err(run_err)?;
    let spec = ocp.spec();
    let ctrl = crate::any_spec::controller_index(spec, Some(&p.controller))?;
    let params = crate::any_spec::spec_params(spec, Some(&p.target), &p.params)?;
    crate::any_spec::ref_problem(ocp, &p.x0, params, ctrl, p.mode.as_deref())
}

fn cost_parts_json(outputs: f64, inputs: f64, soft: f64, terminal: f64) -> Value {
    json!({ "outputs": outputs, "inputs": inputs, "soft": soft, "terminal": terminal })
}

/// `tsov solve`.
pub fn solve_cmd(a: &SolveArgs) -> Result<(), CliError> {
    let init = match &a.init {
        Some(text) => Some(parse_list("--init", text, text.split(',').count())?),
        None => None,
    };
    if let Some(path) = &a.problem.spec {
        return crate::any_spec::solve_spec(a, path, init.as_deref());
    }
    let a = &a.problem;
    let p = problem(a)?;
    let mut out = match a.solver.unwrap_or(SolverKind::Generated) {
        SolverKind::Generated => generated_any(&p, None, init.as_deref())?,
        SolverKind::Reference => {
            let r = reference_for(&p)?;
            crate::any_spec::reference_solve_json(&r, &p.x0, init.as_deref())?
        }
    };
    set_config(&mut out, p.config);
    print_json(&out)
}

/// Names the fish configuration in a reference solve's JSON.
fn set_config(out: &mut Value, config: Config) {
    if let Value::Object(map) = out {
        map.insert("config".into(), json!(config.name()));
    }
}

/// `tsov eval`.
pub fn eval_cmd(a: &EvalArgs) -> Result<(), CliError> {
    let a_p = &a.problem;
    let n = a.controls.split(',').count();
    let controls = parse_list("--controls", &a.controls, n)?;
    if let Some(path) = &a_p.spec {
        return crate::any_spec::eval_spec(a, path, &controls);
    }
    let p = problem(a_p)?;
    let mut out = match a_p.solver.unwrap_or(SolverKind::Generated) {
        SolverKind::Generated => generated_any(&p, Some(&controls), None)?,
        SolverKind::Reference => {
            let r = reference_for(&p)?;
            crate::any_spec::reference_eval_json(&r, &p.x0, &controls)?
        }
    };
    set_config(&mut out, p.config);
    print_json(&out)
}

pub(crate) fn print_json(v: &Value) -> Result<(), CliError> {
    let text = serde_json::to_string_pretty(v).map_err(run_err)?;
    print_out(&text)
}

/// Prints `text` and a newline on stdout; a closed pipe (`tsov ... | head`) is not an error.
pub fn print_out(text: &str) -> Result<(), CliError> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(run_err(e)),
        _ => Ok(()),
    }
}

/// `tsov sim`.
pub fn sim_cmd(a: &SimArgs) -> Result<(), CliError> {
    if let Some(path) = &a.spec {
        if a.estimator.is_some() {
            return Err(usage(
                "--estimator: the fish only (a spec's closed loop measures its whole state)",
            ));
        }
        return crate::spec_sim::sim_spec(a, path);
    }
    let controller_name = a.controller.clone().unwrap_or_else(|| "tsov".to_owned());
    let name = controller_name.as_str();
    if !ALL_CONTROLLERS.contains(&name) && !nmpc::DEFAULT_SPEC_CONTROLLERS.contains(&name) {
        return Err(CliError::Usage(format!(
            "--controller: unknown controller `{name}` (expected one of {}, or with --config \
             default also tsov_pose)",
            ALL_CONTROLLERS.join(", ")
        )));
    }
    let target = a
        .target
        .as_deref()
        .ok_or_else(|| usage("--target: required for the fish (`X,Y`)"))?;
    let target = array::<2>("--target", target)?;
    let pose = array::<3>("--start", a.start.as_deref().unwrap_or("0,0,0"))?;
    let current = match &a.current {
        Some(text) => {
            let c = array::<2>("--current", text)?;
            if c.iter().any(|v| v.abs() > MAX_CURRENT_MPS) {
                return Err(usage("--current: each component must be in [-10, 10] m/s"));
            }
            WaterCurrent { vx: c[0], vy: c[1] }
        }
        None => WaterCurrent::default(),
    };
    let duration = a.duration.unwrap_or(100.0);
    let faults = a.faults.faults()?;
    let seed = a.seed.unwrap_or(0);
    let params = crate::sweep::parse_params(&a.params)?;
    let config: Config = a.config.unwrap_or(ConfigArg::Default).into();
    let factory = factory_for(
        name,
        config,
        &params,
        tsov_runtime::Policy::Converged,
        a.estimator.unwrap_or_default(),
        faults.noise_sigma,
    )?;
    let out = match &a.out {
        Some(dir) => Some(prepare_out(dir, a.force)?),
        None => None,
    };
    let mut controller = factory.build();
    let plant_params = faults.plant_params(seed).map_err(usage)?;
    let mut plant =
        PlantKind::from(a.plant.unwrap_or(PlantArg::Averaged)).make_with(current, plant_params);
    let start = [pose[0], pose[1], pose[2], 0.0, 0.0, 0.0];
    let settings = tsov_fish::closed_loop::RunSettings {
        duration_s: duration,
        control_period_s: 1.0,
        faults,
        seed,
    };
    let record = tsov_fish::closed_loop::run_with(
        controller.as_mut(),
        plant.as_mut(),
        target,
        start,
        &settings,
    );
    if let Some(out) = out {
        let dir = out.path();
        let stem = tsov_fish::experiments::run_stem(name, target);
        tsov_fish::write_json(&dir.join(format!("{stem}.json")), &record.summary)
            .map_err(run_err)?;
        record
            .write_csv(&dir.join(format!("{stem}.csv")))
            .map_err(run_err)?;
        tsov_fish::report::run_figures(&record, dir, &stem).map_err(run_err)?;
        let dest = commit_out(out, Some(seed))?;
        eprintln!("wrote {}", dest.display());
    }
    if a.json || a.out.is_none() {
        let text = serde_json::to_string_pretty(&record.summary).map_err(run_err)?;
        print_out(&text)?;
    }
    Ok(())
}

/// Refuses `--spec` on a command of the fish study.
pub(crate) fn fish_only(command: &str, spec_given: bool) -> Result<(), CliError> {
    if spec_given {
        return Err(usage(format!(
            "--spec: `tsov {command}` belongs to the robotic fish study and runs only the fish \
             specs; for a spec of your own use `tsov check SPEC` and `tsov solve|eval|sim \
             --spec FILE`"
        )));
    }
    Ok(())
}

/// `tsov paper`.
pub fn paper_cmd(a: &PaperArgs) -> Result<(), CliError> {
    fish_only("paper", a.spec.is_some())?;
    let out = prepare_out(&a.out, a.force)?;
    let config: Config = a.config.into();
    let factories = paper_factories_with(config, a.estimator, a.noise)?;
    let mut sweep = SweepConfig::paper();
    sweep.duration_s = a.duration;
    sweep.noise_sigma = a.noise;
    let results =
        tsov_fish::paper_sweep(&factories, &tsov_fish::experiments::PAPER_TARGETS, &sweep);
    let comparison = (a.compare_cases > 0).then(|| {
        tsov_fish::report::Comparison::run(
            &tsov_fish::experiments::PAPER_TARGETS,
            a.duration,
            a.compare_cases,
            a.compare_seed,
        )
    });
    let written = tsov_fish::report::write_paper_with_comparison(
        &results,
        config,
        out.path(),
        comparison.as_ref(),
    )
    .map_err(run_err)?;
    let dest = commit_out(out, Some(a.compare_seed))?;
    eprintln!("wrote {} files under {}", written.len() + 1, dest.display());
    print_out(&results.terminal_error_table())
}

/// The controllers of `tsov paper` for `config`: without an estimator the paper's set; with
/// the EKF every NMPC controller behind it (named as without, so the report's tables line
/// up) and the HOV-PID baseline on the measurement.
fn paper_factories_with(
    config: Config,
    estimator: EstimatorArg,
    noise_sigma: f64,
) -> Result<Vec<tsov_fish::experiments::ControllerFactory>, CliError> {
    if estimator == EstimatorArg::None {
        return Ok(nmpc::paper_factories(config));
    }
    let mut factories = Vec::new();
    for name in ALL_CONTROLLERS {
        let mut f = if name == "hov-pid" {
            nmpc::factory(name, config).map_err(usage)?
        } else {
            factory_for(
                name,
                config,
                &[],
                tsov_runtime::Policy::Converged,
                estimator,
                noise_sigma,
            )?
        };
        f.name = name.to_owned();
        factories.push(f);
    }
    Ok(factories)
}

/// `tsov deploy`.
pub fn deploy_cmd(a: &DeployArgs) -> Result<(), CliError> {
    fish_only("deploy", a.spec.is_some())?;
    let factory = factory_for(
        "tsov",
        a.config.into(),
        &[],
        tsov_runtime::Policy::Converged,
        a.estimator,
        a.noise,
    )?;
    let out = prepare_out(&a.out, a.force)?;
    let mut cfg = tsov_fish::deploy::DeployConfig::new(a.sensors, a.seed);
    cfg.noise_sigma = a.noise;
    let results = tsov_fish::deploy::deploy_mission(&factory, &cfg);
    let mut written = results.write(out.path()).map_err(run_err)?;
    written.extend(tsov_fish::figures::deploy_figures(&results, out.path()).map_err(run_err)?);
    let dest = commit_out(out, Some(a.seed))?;
    eprintln!("wrote {} files under {}", written.len() + 1, dest.display());
    let text = serde_json::to_string_pretty(&json!({
        "order": results.order,
        "tour_length_m": results.tour_length_m,
        "optimal_tour_length_m": results.optimal_tour_length_m,
        "ga_gap": results.ga_gap,
        "total_time_s": results.total_time_s,
        "all_arrived": results.all_arrived,
    }))
    .map_err(run_err)?;
    print_out(&text)
}

/// The fish controller `name` of `config` with `params`, under `policy`, behind the
/// `estimator` (whose measurement noise is `noise_sigma`). The EKF feeds a converged
/// controller only: a real-time policy with it is refused.
pub fn factory_for(
    name: &str,
    config: Config,
    params: &[(String, f64)],
    policy: tsov_runtime::Policy,
    estimator: EstimatorArg,
    noise_sigma: f64,
) -> Result<tsov_fish::experiments::ControllerFactory, CliError> {
    let kind: tsov_fish::ekf::EstimatorKind = estimator.into();
    if kind == tsov_fish::ekf::EstimatorKind::None {
        return nmpc::factory_with_policy(name, config, params, policy)
            .map_err(|e| CliError::Usage(e.0));
    }
    if policy != tsov_runtime::Policy::Converged {
        return Err(CliError::Usage(
            "--estimator ekf: the filter feeds the converged controller; use --policy converged"
                .into(),
        ));
    }
    tsov_fish::ekf::factory_with_estimator(name, config, params, kind, noise_sigma)
        .map_err(|e| CliError::Usage(e.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_are_checked() {
        assert_eq!(parse_list("--t", "1, -2", 2).unwrap(), vec![1.0, -2.0]);
        let e = parse_list("--t", "1", 2).unwrap_err().to_string();
        assert_eq!(e, "--t: expected 2 comma-separated numbers, got 1 in `1`");
        let e = parse_list("--t", "1,x", 2).unwrap_err().to_string();
        assert_eq!(e, "--t: item 2 `x` is not a number");
        let e = parse_list("--t", "1,inf", 2).unwrap_err().to_string();
        assert_eq!(e, "--t: item 2 `inf` is not finite");
        let e = parse_list("--t", "NaN,1", 2).unwrap_err().to_string();
        assert_eq!(e, "--t: item 1 `NaN` is not finite");
    }
}
