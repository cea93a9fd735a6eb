//! Evaluation (Section 5.1.4, Tables 5.4 and 5.5): the mean and standard deviation of the return
//! (the game's own score) and of the goals reached per episode, with actions sampled from the
//! hybrid distribution as BlendRL's evaluator does, plus the share of steps in which the logic
//! policy dominated (β < 0.5).
//!
//! An episode is one game (lives included), cut at the stage's episode cap. Every env runs a
//! fixed quota of episodes, so short episodes are not over-represented; envs are seeded
//! `seed + i` and actions drawn from a generator seeded by `seed`, so an evaluation is
//! reproducible.

use std::path::{Path, PathBuf};

use candle_core::Tensor;
use serde::Serialize;

use crate::agent::{sample_actions, Agent, FRAME_SHAPE};
use crate::checkpoint;
use crate::config::Config;
use crate::env::vector::{VecEnv, Workers};
use crate::env::AtariEnv;
use crate::heatmap::{heatmap, Heatmap};
use crate::objects::state_rows;
use crate::error::{Error, Result};
use crate::layout::FEATURES;
use crate::rng::SplitMix64;
use crate::train::{latest_checkpoint, RunInfo, StageSpec};
use crate::proxy::configured_proxy;
use crate::valuation::{Valuation, ValuationKind};

/// One evaluated episode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeResult {
    /// The game's score over the episode.
    pub game_return: f64,
    /// Goals reached.
    pub goals: u32,
    /// Seaquest: divers picked up (the thesis' Seaquest goals); 0 in Kangaroo.
    pub divers: u32,
    /// Agent steps.
    pub length: u32,
    /// Share of its steps with β < 0.5.
    pub logic_share: f64,
}

/// The summary of an evaluation (the `--json` line of `groundrl eval`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalReport {
    /// Number of episodes.
    pub episodes: usize,
    /// Mean return per episode.
    pub return_mean: f64,
    /// Standard deviation of the return (over episodes, population form).
    pub return_std: f64,
    /// Mean goals per episode.
    pub goals_mean: f64,
    /// Standard deviation of the goals.
    pub goals_std: f64,
    /// Mean divers picked up per episode (Seaquest; what Table 5.4 counts as its goals).
    pub divers_mean: f64,
    /// Standard deviation of the divers picked up.
    pub divers_std: f64,
    /// Share of all steps with β < 0.5.
    pub logic_share: f64,
    /// Mean episode length in agent steps.
    pub length_mean: f64,
    /// Every episode, in env order.
    pub per_episode: Vec<EpisodeResult>,
}

/// How to evaluate.
#[derive(Debug, Clone)]
pub struct EvalOptions {
    /// Episodes to run.
    pub episodes: usize,
    /// Seed of envs and action sampling.
    pub seed: u64,
    /// Envs stepped together.
    pub envs: usize,
    /// The groundrl binary for env worker processes (None: all in this process).
    pub worker_exe: Option<PathBuf>,
    /// Processes stepping envs.
    pub workers: usize,
}

/// The agent and stage settings to evaluate: from a run, or from a config with its valuations
/// replaced (the baselines of Table 5.4).
pub struct Subject {
    /// The config.
    pub config: Config,
    /// The stage whose environment and actor mode are used.
    pub stage: StageSpec,
    /// The agent.
    pub agent: Agent,
}

impl Subject {
    /// The agent of a run folder, loaded from its latest checkpoint, in the setting of `stage`.
    pub fn from_run(run: &Path, stage: u8) -> Result<Subject> {
        let info = RunInfo::load(run)?;
        let config = Config::load_with_overrides(&info.config, &info.overrides)?;
        let stage_spec = config.stage(stage)?.clone();
        let agent = Agent::new(&config, stage_spec.actor, config.spec.ppo.seed, &candle_core::Device::Cpu)?;
        let groups = agent.groups();
        checkpoint::load(&latest_checkpoint(run), &config, &groups, agent.device())?;
        drop(groups);
        Ok(Subject { config, stage: stage_spec, agent })
    }

    /// The agent of a config with every learned valuation replaced by `valuation`, untrained
    /// otherwise: `handcrafted` (BlendRL's functions, the BlendRL rows of Table 5.4), `proxy`
    /// (the proxies of the config's `aligner.proxies` used directly, the LLM rows) or
    /// `proxy:DIR` (the grids `DIR/<predicate>.json`, DIR relative to the config).
    pub fn from_config(config: &str, overrides: &[String], valuation: &str, stage: u8) -> Result<Subject> {
        let base = Config::load_with_overrides(config, overrides)?;
        let mut all = overrides.to_vec();
        let learned: Vec<&String> = base.spec.valuations.iter().filter(|(_, k)| **k == ValuationKind::Learned).map(|(n, _)| n).collect();
        let proxies = match valuation.split_once(':') {
            _ if valuation == "handcrafted" => {
                all.extend(learned.iter().map(|name| format!("valuations.{name}=handcrafted")));
                false
            }
            _ if valuation == "learned" => false,
            _ if valuation == "proxy" => true,
            Some(("proxy", dir)) if !dir.is_empty() => {
                all.push(format!("aligner.proxies={dir}"));
                true
            }
            _ => {
                return Err(Error::Invalid(format!("unknown valuation '{valuation}'; expected handcrafted, learned, proxy or proxy:DIR")));
            }
        };
        let config = Config::load_with_overrides(config, &all)?;
        let stage_spec = config.stage(stage)?.clone();
        let mut agent = Agent::new(&config, stage_spec.actor, config.spec.ppo.seed, &candle_core::Device::Cpu)?;
        if proxies {
            let k = config.spec.aligner.grid;
            let device = agent.device().clone();
            let modules = std::iter::once(&mut agent.policy).chain(agent.blender.as_mut());
            for module in modules {
                let names: Vec<String> = module.valuations.learned().map(|(n, _)| n.to_string()).collect();
                for name in names {
                    let grid = configured_proxy(&config, &name, k, &device)?.ok_or_else(|| {
                        Error::config(&config.file, format!("aligner.proxies.{name}"), "no proxy for this learned predicate, so it cannot be used as its valuation")
                    })?;
                    module.valuations.replace(&name, ValuationKind::Proxy(format!("aligner.proxies.{name}")), Valuation::Proxy(grid))?;
                }
            }
        }
        Ok(Subject { config, stage: stage_spec, agent })
    }
}

impl Subject {
    /// Heatmaps (Fig. 5.1) of every spatial valuation of the agent (all but the exact ones)
    /// over the first scene of the stage's environment seeded with `seed`.
    pub fn heatmaps(&self, seed: u64, cols: usize, rows: usize) -> Result<Vec<Heatmap>> {
        let mut env = AtariEnv::new(self.config.game()?, &self.stage.env, seed)?;
        let state = state_rows(env.reset()?, &self.config.layout);
        let scene = Tensor::from_vec(state, (self.config.layout.num_rows(), FEATURES), self.agent.device())?;
        let modules = std::iter::once(&self.agent.policy).chain(self.agent.blender.as_ref());
        let mut maps = Vec::new();
        for module in modules {
            let set = &module.valuations;
            for entry in set.entries().iter().filter(|e| e.kind != ValuationKind::Exact) {
                maps.push(heatmap(entry, set.context(), &scene, cols, rows)?);
            }
        }
        Ok(maps)
    }
}

/// Runs `opts.episodes` episodes of the subject's agent in its stage's environment.
pub fn evaluate(subject: &Subject, opts: &EvalOptions) -> Result<EvalReport> {
    if opts.episodes == 0 {
        return Err(Error::Invalid("evaluate at least one episode".into()));
    }
    let config = &subject.config;
    let agent = &subject.agent;
    let n = opts.envs.clamp(1, opts.episodes);
    let quota: Vec<usize> = (0..n).map(|i| opts.episodes / n + usize::from(i < opts.episodes % n)).collect();
    let workers = match &opts.worker_exe {
        Some(exe) if opts.workers > 1 => Workers::Processes { count: opts.workers, exe: exe.clone() },
        _ => Workers::InProcess,
    };
    let mut envs = VecEnv::new(config.game()?, &subject.stage.env, &config.layout, &config.spec.objects, n, opts.seed, &workers)?;
    let rows = config.layout.num_rows();
    let device = agent.device().clone();
    let mut rng = SplitMix64::new(opts.seed ^ 0xE7A1);
    let mut outputs = envs.reset()?;
    let mut done: Vec<Vec<EpisodeResult>> = vec![Vec::new(); n];
    let mut logic_steps = vec![0u32; n];
    let mut total_steps = 0usize;
    let mut total_logic = 0usize;
    while done.iter().zip(&quota).any(|(d, q)| d.len() < *q) {
        let states: Vec<f32> = outputs.iter().flat_map(|o| o.state.iter().copied()).collect();
        let state = Tensor::from_vec(states, (n, rows, FEATURES), &device)?;
        let frames = if agent.mode.needs_frames() {
            let f: Vec<u8> = outputs.iter().flat_map(|o| o.frames.iter().flatten().copied()).collect();
            let [c, h, w] = FRAME_SHAPE;
            Some(Tensor::from_vec(f, (n, c, h, w), &device)?)
        } else {
            None
        };
        let out = agent.forward(&state, frames.as_ref())?;
        let actions = sample_actions(&out.probs.to_vec2()?, &mut rng);
        let betas: Vec<f32> = out.beta.to_vec1()?;
        outputs = envs.step(&actions)?;
        for (e, o) in outputs.iter().enumerate() {
            if done[e].len() >= quota[e] {
                continue;
            }
            let logic = betas[e] < 0.5;
            logic_steps[e] += u32::from(logic);
            total_steps += 1;
            total_logic += usize::from(logic);
            if let Some(ep) = &o.episode {
                done[e].push(EpisodeResult {
                    game_return: ep.game_return,
                    goals: ep.goals,
                    divers: ep.divers,
                    length: ep.length,
                    logic_share: f64::from(logic_steps[e]) / f64::from(ep.length.max(1)),
                });
                logic_steps[e] = 0;
            }
        }
    }
    let per_episode: Vec<EpisodeResult> = done.into_iter().flatten().collect();
    let (return_mean, return_std) = mean_std(per_episode.iter().map(|e| e.game_return));
    let (goals_mean, goals_std) = mean_std(per_episode.iter().map(|e| f64::from(e.goals)));
    let (divers_mean, divers_std) = mean_std(per_episode.iter().map(|e| f64::from(e.divers)));
    let (length_mean, _) = mean_std(per_episode.iter().map(|e| f64::from(e.length)));
    Ok(EvalReport {
        episodes: per_episode.len(),
        return_mean,
        return_std,
        goals_mean,
        goals_std,
        divers_mean,
        divers_std,
        logic_share: total_logic as f64 / total_steps.max(1) as f64,
        length_mean,
        per_episode,
    })
}

/// Mean and population standard deviation.
fn mean_std(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let v: Vec<f64> = values.collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64;
    (mean, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::mean_std;

    #[test]
    fn mean_and_population_std() {
        let (m, s) = mean_std([2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0].into_iter());
        assert_eq!(m, 5.0);
        assert_eq!(s, 2.0);
    }
}
