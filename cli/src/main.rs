//! The `tsov` command line: compile and check specs, solve one OCP, evaluate a control sequence, run
//! closed loops, reproduce the paper, fly the deployment mission, run the random-target sweep
//! and benchmark.
//!
//! The binary is thin on purpose: every command parses its arguments (clap), calls the
//! crates, and prints JSON or a table. Bad arguments give a message and exit code 2; a failed
//! run gives a message and exit code 1; nothing here panics on user input.

mod any_spec;
mod args;
mod bench;
mod bench_policies;
mod check;
mod commands;
mod faults;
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
    /// Fly TSOV to seeded random targets (1–8 m, any bearing): success, error, time to arrive;
    /// with plant-side faults and shards.
    Sweep(sweep::SweepArgs),
    /// Combine the output directories of `sweep --shard K/N` into the unsharded sweep.
    Merge(sweep::MergeArgs),
    /// Time the generated controller's steps against the reference solver and PANOC.
    Bench(bench::BenchArgs),
}

/// Longest line of an error message: arguments can be arbitrarily long, their echo is cut.
const MAX_LINE: usize = 300;

/// `text` with every line longer than [`MAX_LINE`] characters cut, marked with `…`.
fn clip_lines(text: &str) -> String {
    text.split_inclusive('\n')
        .map(|line| {
            if line.chars().count() <= MAX_LINE {
                line.to_owned()
            } else {
                let mut l: String = line.chars().take(MAX_LINE).collect();
                l.push_str("…\n");
                l
            }
        })
        .collect()
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let text = e.render().to_string();
            if e.use_stderr() {
                eprint!("{}", clip_lines(&text));
            } else {
                print!("{text}");
            }
            return ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2));
        }
    };
    let result = match cli.command {
        Command::Gen(a) => generate::gen_cmd(&a),
        Command::Check(a) => check::check_cmd(&a),
        Command::Solve(a) => commands::solve_cmd(&a),
        Command::Eval(a) => commands::eval_cmd(&a),
        Command::Sim(a) => commands::sim_cmd(&a),
        Command::Paper(a) => commands::paper_cmd(&a),
        Command::Deploy(a) => commands::deploy_cmd(&a),
        Command::Sweep(a) => sweep::sweep_cmd(&a),
        Command::Merge(a) => sweep::merge_cmd(&a),
        Command::Bench(a) => bench::bench_cmd(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let msg = e.to_string();
            // Spec and codegen errors carry their own `error:` label (`file:line:col: error:`).
            let first = msg.lines().next().unwrap_or("");
            let labelled = if first.starts_with("error:") || first.contains(": error: ") {
                msg
            } else {
                format!("error: {msg}")
            };
            eprintln!("{}", clip_lines(&labelled).trim_end());
            ExitCode::from(e.exit_code())
        }
    }
}
