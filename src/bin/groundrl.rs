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
    /// Without a command: `groundrl tui` (Kangaroo stage 1 on the built-in config).
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Logic programs: validate rule files against a config's object layout.
    Logic {
        #[command(subcommand)]
        command: LogicCommand,
    },
    /// Train a stage of the two-stage pipeline (Section 5.1.3) into a run folder.
    Train(TrainArgs),
    /// Train with the terminal UI: concept heatmaps, β, clause weights, curves and the game.
    Tui(TuiArgs),
    /// Evaluate an agent: mean ± std of return and goals per episode (Tables 5.4, 5.5).
    Eval(EvalArgs),
    /// Heatmaps of an agent's spatial valuations over the first scene of a stage (Fig. 5.1).
    Heatmap(HeatmapArgs),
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

#[derive(clap::Args)]
struct TrainArgs {
    /// Game config: a YAML file or a built-in name (kangaroo, seaquest).
    #[arg(long, default_value = "kangaroo")]
    config: String,
    /// Training stage: 1 (logic policy and its valuations) or 2 (neural policy and blender).
    #[arg(long, default_value_t = 1)]
    stage: u8,
    /// Agent steps of the stage (overrides stageN.total_steps).
    #[arg(long)]
    steps: Option<u64>,
    /// Run folder (default: runs/GAME-stageN-SEED-TIME).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue the run in --out from its last checkpoint.
    #[arg(long)]
    resume: bool,
    /// The stage-1 run whose logic actor and valuations stage 2 loads.
    #[arg(long)]
    from: Option<PathBuf>,
    /// Progress line instead of the terminal UI (also when stdout is not a terminal).
    #[arg(long)]
    headless: bool,
    /// Config overrides, KEY=VALUE with dotted keys (e.g. --set ppo.envs=8).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

#[derive(clap::Args, Default)]
struct TuiArgs {
    /// Game config: a YAML file or a built-in name (kangaroo, seaquest).
    #[arg(long, default_value = "kangaroo")]
    config: String,
    /// Training stage: 1 or 2.
    #[arg(long, default_value_t = 1)]
    stage: u8,
    /// Continue this run folder from its last checkpoint.
    #[arg(long, conflicts_with = "out")]
    run: Option<PathBuf>,
    /// Run folder of a fresh run (default: runs/GAME-stageN-SEED-TIME).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Agent steps of the stage (overrides stageN.total_steps).
    #[arg(long)]
    steps: Option<u64>,
    /// The stage-1 run whose logic actor and valuations stage 2 loads.
    #[arg(long)]
    from: Option<PathBuf>,
    /// Config overrides, KEY=VALUE with dotted keys (e.g. --set ppo.envs=8).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

/// Which agent to look at: a run, or a config with replaced valuations.
#[derive(clap::Args)]
struct AgentArgs {
    /// A run folder (its config and latest checkpoint).
    #[arg(long, conflicts_with_all = ["config", "valuation"])]
    run: Option<PathBuf>,
    /// Game config, with --valuation: an untrained agent with replaced valuations.
    #[arg(long)]
    config: Option<String>,
    /// With --config: handcrafted (BlendRL's valuation functions), proxy (the config's
    /// aligner.proxies used as valuations), proxy:DIR (grids DIR/<predicate>.json) or learned.
    #[arg(long)]
    valuation: Option<String>,
    /// The stage whose environment and actor are used.
    #[arg(long, default_value_t = 1)]
    stage: u8,
    /// Config overrides, KEY=VALUE (with --config).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

#[derive(clap::Args)]
struct EvalArgs {
    #[command(flatten)]
    agent: AgentArgs,
    /// Episodes to run.
    #[arg(long, default_value_t = 20)]
    episodes: usize,
    /// Seed of envs and action sampling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Envs stepped together.
    #[arg(long, default_value_t = 8)]
    envs: usize,
    /// Processes stepping envs, this one included.
    #[arg(long, default_value_t = 2)]
    workers: usize,
    /// Print one JSON object on the last line.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct HeatmapArgs {
    #[command(flatten)]
    agent: AgentArgs,
    /// Only these predicates (default: all spatial ones).
    #[arg(long = "predicate")]
    predicates: Vec<String>,
    /// Seed of the scene.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Grid columns.
    #[arg(long, default_value_t = 40)]
    cols: usize,
    /// Grid rows.
    #[arg(long, default_value_t = 35)]
    rows: usize,
    /// Print JSON (one heatmap object per line) instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Training steps per second of a stage beside its envs alone, measured in the same run.
    Train {
        /// Game config: a YAML file or a built-in name.
        #[arg(long, default_value = "kangaroo")]
        config: String,
        /// The stage (2 trains the CNN; without a stage-1 run its logic actor is untrained).
        #[arg(long, default_value_t = 1)]
        stage: u8,
        /// PPO updates to time.
        #[arg(long, default_value_t = 3)]
        updates: usize,
        /// Config overrides, KEY=VALUE.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Print one JSON object on the last line.
        #[arg(long)]
        json: bool,
    },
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
    // While the terminal UI is up, log lines would tear its screen: they are dropped then.
    let writer = || -> Box<dyn std::io::Write> {
        if TUI_ACTIVE.load(std::sync::atomic::Ordering::SeqCst) {
            Box::new(std::io::sink())
        } else {
            Box::new(std::io::stderr())
        }
    };
    tracing_subscriber::fmt().with_env_filter(filter).with_writer(writer).without_time().init();
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let Some(command) = cli.command else {
        return tui(TuiArgs { config: "kangaroo".into(), stage: 1, ..TuiArgs::default() });
    };
    match command {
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
        Command::Bench { command: BenchCommand::Train { config, stage, updates, set, json } } => {
            let scratch = tempfile_dir()?;
            let mut overrides = set.clone();
            if stage == 2 {
                // Nothing to load: the stage-2 bench times the learner, not a trained logic actor.
                overrides.push("stage2.load=[]".into());
            }
            let info = groundrl::train::RunInfo { config, overrides, stage, from: None };
            let opts = groundrl::train::TrainOptions { info, out: scratch.clone(), resume: false, worker_exe: Some(std::env::current_exe()?) };
            let result = groundrl::train::bench(&opts, updates);
            let _ = std::fs::remove_dir_all(&scratch);
            let r = result?;
            println!(
                "stage {}: training {:.0} SPS, envs alone {:.0} SPS, ratio {:.3} ({} envs, {} processes; per update: rollout {:.1} s, learning {:.1} s)",
                r.stage, r.train_sps, r.env_sps, r.ratio, r.envs, r.workers, r.rollout_s, r.learn_s
            );
            if json {
                println!("{}", serde_json::to_string(&r)?);
            }
            Ok(())
        }
        Command::Heatmap(args) => {
            let subject = subject(&args.agent)?;
            let maps = subject.heatmaps(args.seed, args.cols, args.rows)?;
            let chosen: Vec<_> = maps.iter().filter(|m| args.predicates.is_empty() || args.predicates.contains(&m.predicate)).collect();
            if chosen.is_empty() {
                let names: Vec<&str> = maps.iter().map(|m| m.predicate.as_str()).collect();
                anyhow::bail!("no such spatial predicate; this agent has: {}", names.join(", "));
            }
            for m in chosen {
                if args.json {
                    println!("{}", serde_json::json!({"predicate": m.predicate, "source": m.source, "cols": m.cols, "rows": m.rows, "values": m.values, "references": m.references}));
                } else {
                    println!("{} ({}), references marked O:\n{}", m.predicate, m.source, m.to_ascii());
                }
            }
            Ok(())
        }
        Command::Train(args) => train(args),
        Command::Tui(args) => tui(args),
        Command::Eval(args) => eval(args),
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

/// Set while the terminal UI owns the screen.
static TUI_ACTIVE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

extern "C" fn on_sigint(_: libc::c_int) {
    INTERRUPTED.store(true, std::sync::atomic::Ordering::SeqCst);
    // A second Ctrl-C ends the process at once.
    // SAFETY: restoring the default disposition is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, libc::SIG_DFL);
    }
}

/// What starting a run needs, shared by `train` and `tui`.
struct Start<'a> {
    config: &'a str,
    stage: u8,
    steps: Option<u64>,
    out: Option<&'a PathBuf>,
    resume: bool,
    from: Option<&'a PathBuf>,
    set: &'a [String],
}

/// Loads the config and picks the run folder.
fn prepare(s: &Start) -> anyhow::Result<(Config, groundrl::train::TrainOptions)> {
    use groundrl::train::{RunInfo, TrainOptions};
    let mut overrides = s.set.to_vec();
    if let Some(steps) = s.steps {
        overrides.push(format!("stage{}.total_steps={steps}", s.stage));
    }
    let config = Config::load_with_overrides(s.config, &overrides).with_context(|| format!("loading config '{}'", s.config))?;
    let out = match (s.out, s.resume) {
        (Some(out), _) => out.clone(),
        (None, true) => anyhow::bail!("--resume needs --out RUN_FOLDER"),
        (None, false) => {
            let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
            PathBuf::from(format!("runs/{}-stage{}-seed{}-{secs}", config.spec.game, s.stage, config.spec.ppo.seed))
        }
    };
    let info = RunInfo { config: s.config.to_string(), overrides, stage: s.stage, from: s.from.cloned() };
    let opts = TrainOptions { info, out, resume: s.resume, worker_exe: Some(std::env::current_exe()?) };
    Ok((config, opts))
}

fn install_sigint() {
    // SAFETY: installing a handler that only stores to an atomic.
    unsafe {
        libc::signal(libc::SIGINT, on_sigint as *const () as libc::sighandler_t);
    }
}

fn tui(args: TuiArgs) -> anyhow::Result<()> {
    let start = Start {
        config: &args.config,
        stage: args.stage,
        steps: args.steps,
        out: args.run.as_ref().or(args.out.as_ref()),
        resume: args.run.is_some(),
        from: args.from.as_ref(),
        set: &args.set,
    };
    let (config, opts) = prepare(&start)?;
    open_tui(&config, &opts)
}

/// Starts training and shows it in the terminal UI until it ends.
fn open_tui(config: &Config, opts: &groundrl::train::TrainOptions) -> anyhow::Result<()> {
    use groundrl::tui::{editable_proxies, App, RunLabel};
    use std::io::IsTerminal;
    if !std::io::stdout().is_terminal() {
        anyhow::bail!("the terminal UI needs a terminal; use `groundrl train --headless` for a progress line");
    }
    let stage = opts.info.stage;
    eprintln!("starting {} stage {} into {} …", config.spec.game, stage, opts.out.display());
    install_sigint();
    let handle = groundrl::train::spawn(opts, None)?;
    let total_steps = handle.total_steps;
    let label = RunLabel {
        game: config.spec.game.clone(),
        stage,
        total_updates: handle.total_updates,
        first_update: handle.first_update,
        total_steps,
        out: handle.out.clone(),
    };
    let out = handle.out.clone();
    let mut app = App::new(label, !groundrl::tui::no_color());
    app.editable = editable_proxies(config);
    TUI_ACTIVE.store(true, std::sync::atomic::Ordering::SeqCst);
    let result = groundrl::tui::run(handle, app, Some(&INTERRUPTED));
    TUI_ACTIVE.store(false, std::sync::atomic::Ordering::SeqCst);
    result?;
    eprintln!("run folder: {} (continue with: groundrl tui --run {})", out.display(), out.display());
    Ok(())
}

fn train(args: TrainArgs) -> anyhow::Result<()> {
    use groundrl::train::{spawn, Event};
    let start = Start {
        config: &args.config,
        stage: args.stage,
        steps: args.steps,
        out: args.out.as_ref(),
        resume: args.resume,
        from: args.from.as_ref(),
        set: &args.set,
    };
    let (config, opts) = prepare(&start)?;
    if !args.headless {
        use std::io::IsTerminal;
        if std::io::stdout().is_terminal() {
            return open_tui(&config, &opts);
        }
        tracing::info!("stdout is not a terminal; showing the headless progress line");
    }
    let out = opts.out.clone();
    install_sigint();
    let handle = spawn(&opts, None)?;
    eprintln!(
        "training {} stage {} into {} (update {} of {}); Ctrl-C stops after the current update with a checkpoint",
        config.spec.game, args.stage, handle.out.display(), handle.first_update, handle.total_updates
    );
    let mut stopping = false;
    loop {
        if INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst) && !stopping {
            stopping = true;
            eprintln!("\nstopping after the current update ...");
            handle.stop();
        }
        match handle.next_event(std::time::Duration::from_millis(200)) {
            Some(Event::Update(m)) => eprint!("\r{}", progress_line(&m, handle.total_updates)),
            Some(Event::Checkpoint(p)) => tracing::debug!("checkpoint {}", p.display()),
            Some(Event::Finished) => break,
            Some(Event::Failed(e)) => {
                eprintln!();
                anyhow::bail!("training failed: {e}");
            }
            Some(Event::ProxiesRejected(e)) => tracing::warn!("new proxies rejected: {e}"),
            Some(Event::Paused | Event::Resumed | Event::ProxiesReloaded(_)) | None => {}
        }
    }
    eprintln!();
    handle.join()?;
    eprintln!("run folder: {} (continue with: groundrl train --resume --out {})", out.display(), out.display());
    Ok(())
}

/// The headless progress line of one update.
fn progress_line(m: &groundrl::train::Metrics, total: usize) -> String {
    let f = |k: &str| m.get(k).and_then(|v| v.as_f64());
    let opt = |k: &str, digits: usize| f(k).map_or("–".to_string(), |v| format!("{v:.digits$}"));
    let update = m.get("update").and_then(|v| v.as_u64()).unwrap_or(0) as usize;
    let width = 24;
    let filled = (update * width / total.max(1)).min(width);
    format!(
        "[{}{}] {update}/{total} | {} steps | {} SPS | return {} | goals {} | L_CA {} (c {})   ",
        "#".repeat(filled),
        ".".repeat(width - filled),
        m.get("global_step").and_then(|v| v.as_u64()).unwrap_or(0),
        opt("charts/SPS", 0),
        opt("charts/episodic_return", 1),
        opt("charts/goals", 2),
        opt("losses/concept_alignment", 4),
        opt("losses/concept_alignment_coef", 3),
    )
}

/// A fresh scratch folder under the system's temporary folder.
fn tempfile_dir() -> anyhow::Result<PathBuf> {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0);
    let dir = std::env::temp_dir().join(format!("groundrl-bench-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    Ok(dir)
}

/// The agent of a run, or of a config with replaced valuations.
fn subject(a: &AgentArgs) -> anyhow::Result<groundrl::eval::Subject> {
    use groundrl::eval::Subject;
    Ok(match (&a.run, &a.config) {
        (Some(run), _) => Subject::from_run(run, a.stage).with_context(|| format!("loading run {}", run.display()))?,
        (None, Some(config)) => {
            let valuation = a.valuation.as_deref().context("--config needs --valuation handcrafted|proxy|proxy:DIR|learned")?;
            Subject::from_config(config, &a.set, valuation, a.stage)?
        }
        (None, None) => anyhow::bail!("give --run RUN_FOLDER, or --config C --valuation handcrafted|proxy|proxy:DIR|learned"),
    })
}

fn eval(args: EvalArgs) -> anyhow::Result<()> {
    use groundrl::eval::{evaluate, EvalOptions};
    let subject = subject(&args.agent)?;
    let opts = EvalOptions {
        episodes: args.episodes,
        seed: args.seed,
        envs: args.envs,
        worker_exe: Some(std::env::current_exe()?),
        workers: args.workers,
    };
    let report = evaluate(&subject, &opts)?;
    let divers = if subject.config.spec.game == "seaquest" {
        format!(", divers picked up {:.2} ± {:.2}", report.divers_mean, report.divers_std)
    } else {
        String::new()
    };
    println!(
        "{} episodes: return {:.1} ± {:.1}, goals {:.2} ± {:.2}{divers}, logic share {:.3}, mean length {:.0}",
        report.episodes, report.return_mean, report.return_std, report.goals_mean, report.goals_std, report.logic_share, report.length_mean
    );
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    }
    Ok(())
}
