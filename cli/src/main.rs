//! The `tsov` command line: compile and check specs, solve one OCP, evaluate a control sequence, run
//! closed loops, reproduce the paper, fly the deployment mission, run the random-target sweep
//! and benchmark.
//!
//! The binary is thin on purpose: every command parses its arguments (clap), calls the
//! crates, and prints JSON or a table. Bad arguments give a message and exit code 2; a failed
//! run gives a message and exit code 1; nothing here panics on user input.

mod any_spec;
mod bench;
mod check;
mod commands;
mod generate;
mod spec_sim;
mod sweep;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// tsov: a compiler for nonlinear model predictive controllers.
#[derive(Parser, Debug)]
#[command(name = "tsov", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Compile a spec: print or write the generated Rust, its operation counts, or a crate.
    Gen(generate::GenArgs),
    /// Validate a spec and print its dimensions and items (states, inputs, params, outputs,
    /// constraints, modes, controllers, target).
    Check(check::CheckArgs),
    /// Solve one OCP from a state and print the solution as JSON (the fish, or any spec with
    /// `--spec FILE`).
    Solve(commands::SolveArgs),
    /// Evaluate a given control sequence (no optimisation) and print trajectory and cost (the
    /// fish, or any spec with `--spec FILE`).
    Eval(commands::EvalArgs),
    /// One closed-loop run of a controller toward a target (the fish, or any spec with
    /// `--spec FILE` on its own dynamics).
    Sim(commands::SimArgs),
    /// Reproduce the paper's Sect. 4.1–4.2: six controllers, eight targets, figures, report.
    Paper(commands::PaperArgs),
    /// The sensor-network deployment mission of Sect. 4.3.
    Deploy(commands::DeployArgs),
    /// Fly TSOV to seeded random targets (1–8 m, any bearing): success, error, time to arrive.
    Sweep(sweep::SweepArgs),
    /// Time the generated controller's steps against the reference solver and PANOC.
    Bench(bench::BenchArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Gen(a) => generate::gen_cmd(&a),
        Command::Check(a) => check::check_cmd(&a),
        Command::Solve(a) => commands::solve_cmd(&a),
        Command::Eval(a) => commands::eval_cmd(&a),
        Command::Sim(a) => commands::sim_cmd(&a),
        Command::Paper(a) => commands::paper_cmd(&a),
        Command::Deploy(a) => commands::deploy_cmd(&a),
        Command::Sweep(a) => sweep::sweep_cmd(&a),
        Command::Bench(a) => bench::bench_cmd(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
