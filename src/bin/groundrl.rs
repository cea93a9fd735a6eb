//! The groundrl command line: a thin view over the library.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use groundrl::config::Config;
use groundrl::grounding::ProgramSummary;

/// Grounding relational concepts in neuro-symbolic reinforcement learning (BlendRL with learned
/// valuations and a concept aligner).
#[derive(Parser)]
#[command(name = "groundrl", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Logic programs: validate rule files against a config's object layout.
    Logic {
        #[command(subcommand)]
        command: LogicCommand,
    },
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        command: BenchCommand,
    },
    /// Internal: serve envs of a vector env over stdin/stdout (started by the trainer).
    #[command(name = "__env-worker", hide = true)]
    EnvWorker,
    /// Objects from RAM as OCAtari 2.2.1 reports them: reads JSON lines with a `ram` array of 128
    /// bytes from stdin (`"kind": "reset"` starts an episode), writes `{"objects": [...]}` lines.
    Objects {
        /// kangaroo or seaquest.
        #[arg(long)]
        game: String,
        /// Include the HUD slots (score, time or oxygen, lives).
        #[arg(long)]
        hud: bool,
    },
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Env steps per second with object extraction and the stage-1 modifications, beside the
    /// bare emulator measured in the same run.
    Env {
        /// kangaroo or seaquest.
        #[arg(long)]
        game: String,
        /// Agent steps to time (over all envs).
        #[arg(long, default_value_t = 4000)]
        steps: u64,
        /// Processes stepping envs in parallel, this one included (0 or 1: all in this process).
        #[arg(long, default_value_t = 0)]
        workers: usize,
        /// Number of envs (default: 2 per worker, at least 1).
        #[arg(long)]
        envs: Option<usize>,
        /// Also produce the neural observation (84×84 grayscale, stack of 4).
        #[arg(long)]
        frames: bool,
        /// Print one JSON object on the last line.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand)]
enum LogicCommand {
    /// Check the config's policy and blending programs (or the given rule files) and print
    /// their predicates, clauses and numbers of groundings.
    Check {
        /// Game config: a YAML file, or a built-in name (kangaroo, seaquest).
        #[arg(long, default_value = "kangaroo")]
        config: String,
        /// Rule files to check instead of the config's programs.
        programs: Vec<PathBuf>,
    },
}

fn main() -> ExitCode {
    // Progress (e.g. provisioning the Python side) is shown at level info unless RUST_LOG says otherwise.
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).without_time().init();
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Bench { command: BenchCommand::Env { game, steps, workers, envs, frames, json } } => {
            let game = groundrl::objects::Game::from_name(&game)
                .with_context(|| format!("unknown game '{game}'; games: kangaroo, seaquest"))?;
            let backend = if workers == 0 {
                groundrl::env::vector::Workers::InProcess
            } else {
                groundrl::env::vector::Workers::Processes { count: workers, exe: std::env::current_exe()? }
            };
            let envs = envs.unwrap_or((2 * workers).max(1));
            let r = groundrl::env::bench::run(game, steps, envs, &backend, frames)?;
            if json {
                println!("{}", serde_json::to_string(&r)?);
            } else {
                println!(
                    "{}: {:.0} steps/s with extraction and modifications ({} envs, {} workers), bare emulator {:.0} steps/s, ratio {:.3}",
                    r.game, r.steps_per_sec, r.envs, r.workers, r.raw_steps_per_sec, r.ratio
                );
            }
            Ok(())
        }
        Command::EnvWorker => {
            let out = groundrl::env::vector::protocol_stdout()?;
            Ok(groundrl::env::vector::worker_main(std::io::stdin().lock(), out)?)
        }
        Command::Objects { game, hud } => {
            let game = groundrl::objects::Game::from_name(&game)
                .with_context(|| format!("unknown game '{game}'; games: kangaroo, seaquest"))?;
            let stdin = std::io::stdin().lock();
            let stdout = std::io::BufWriter::new(std::io::stdout().lock());
            groundrl::objects::run_stream(game, hud, stdin, stdout)?;
            Ok(())
        }
        Command::Logic { command: LogicCommand::Check { config, programs } } => {
            let config = Config::load_or_builtin(&config).with_context(|| format!("loading config '{config}'"))?;
            if programs.is_empty() {
                for program in [&config.policy, &config.blending] {
                    println!("{}", ProgramSummary::new(program, &config.layout));
                }
            } else {
                for path in &programs {
                    let program = config.load_program_file(path)?;
                    println!("{}", ProgramSummary::new(&program, &config.layout));
                }
            }
            Ok(())
        }
    }
}
