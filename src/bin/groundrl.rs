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
    tracing_subscriber::fmt().with_env_filter(tracing_subscriber::EnvFilter::from_default_env()).with_writer(std::io::stderr).init();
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
