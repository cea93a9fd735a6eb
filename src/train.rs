//! The two-stage training pipeline of Section 5.1.3 and the runs it writes.
//!
//! Stage 1 learns the logic policy alone (β fixed at 0, no neural forward or backward, enemies
//! disabled, episodes capped at 3000 steps, goal-only reward, action repeat 4, clause weights
//! fixed, valuations learned, aligned to their proxies by Eq. 4.9). Stage 2 loads the stage-1
//! logic actor and valuations, freezes them, and trains the neural actor/critic and the blender
//! from scratch with enemies on, no cap, step size 1 and reward 20 per goal and 1 per other
//! point. Both stages are settings in the game config (`stage1`, `stage2`).
//!
//! A run folder holds `run.json` (how the run was started), `config.yaml` (the resolved config),
//! `metrics.jsonl` (one JSON line per PPO update) and `checkpoints/latest.safetensors`, written
//! atomically every `checkpoint_every` updates with everything needed to continue exactly:
//! parameters, optimizer moments, the sampling generator and the state of every environment.
//! [`Trainer`] is the loop; [`spawn`] runs it on a background thread behind a
//! [`TrainerHandle`] (pause, resume, stop, and a stream of snapshots) that the CLI, the TUI and
//! the notebooks share.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, Sender, TryRecvError};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use candle_core::{DType, Device, Tensor, Var};
use serde::{Deserialize, Serialize};

use crate::agent::{sample_actions, ActorMode, Agent, FRAME_SHAPE, GROUPS};
use crate::aligner::ConceptAligner;
use crate::checkpoint;
use crate::config::Config;
use crate::env::vector::{EnvOutput, EpisodeStats, VecEnv, VecEnvSnapshot, Workers};
use crate::env::EnvSpec;
use crate::error::{Error, Result};
use crate::heatmap::{heatmap, standalone_valuation, Heatmap, Standalone};
use crate::valuation::ProxyGrid;
use crate::layout::FEATURES;
use crate::logic_policy::Role;
use crate::ppo::{self, Adam};
use crate::rng::SplitMix64;

/// Settings of one training stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageSpec {
    /// Which policies act: `logic` (β = 0), `hybrid` or `neural` (β = 1).
    pub actor: ActorMode,
    /// Agent steps of the whole stage, summed over envs (the T of the learning-rate schedule
    /// and of Eq. 4.9).
    pub total_steps: u64,
    /// The environment of this stage.
    pub env: EnvSpec,
    /// Parameter groups that are not trained (see [`crate::agent::GROUPS`]).
    #[serde(default)]
    pub freeze: Vec<String>,
    /// Groups loaded from the run given by `--from` (stage 2: the stage-1 logic actor and its
    /// valuations).
    #[serde(default)]
    pub load: Vec<String>,
    /// Processes stepping the envs (this one included); 1 steps all envs in this process.
    #[serde(default = "default_workers")]
    pub workers: usize,
    /// A checkpoint every this many updates.
    #[serde(default = "default_checkpoint_every")]
    pub checkpoint_every: usize,
}

fn default_workers() -> usize {
    2
}
fn default_checkpoint_every() -> usize {
    10
}

impl StageSpec {
    /// The stage-1 defaults of Section 5.1.3 (game-specific modifications come from the config).
    pub fn stage1() -> StageSpec {
        StageSpec {
            actor: ActorMode::Logic,
            total_steps: 10_000_000,
            env: EnvSpec {
                reward: crate::env::RewardMode::Shaped { goal: 1.0, points: 0.0 },
                max_episode_steps: Some(3000),
                action_repeat: 4,
                ..EnvSpec::default()
            },
            freeze: Vec::new(),
            load: Vec::new(),
            workers: default_workers(),
            checkpoint_every: default_checkpoint_every(),
        }
    }

    /// The stage-2 defaults of Section 5.1.3.
    pub fn stage2() -> StageSpec {
        StageSpec {
            actor: ActorMode::Hybrid,
            total_steps: 60_000_000,
            env: EnvSpec {
                reward: crate::env::RewardMode::Shaped { goal: 20.0, points: 1.0 },
                frames: Some(crate::env::frames::FrameSpec::default()),
                ..EnvSpec::default()
            },
            freeze: vec!["valuations".into(), "logic_actor".into()],
            load: vec!["valuations".into(), "logic_actor".into()],
            workers: default_workers(),
            checkpoint_every: default_checkpoint_every(),
        }
    }

    /// Checks the stage's settings; `field` names it in errors (`stage1`, `stage2`).
    pub fn check(&self, file: &str, field: &str) -> Result<()> {
        for (list, name) in [(&self.freeze, "freeze"), (&self.load, "load")] {
            if let Some(g) = list.iter().find(|g| !GROUPS.contains(&g.as_str())) {
                return Err(Error::config(file, format!("{field}.{name}"), format!("unknown parameter group '{g}'; groups: {}", GROUPS.join(", "))));
            }
        }
        if self.actor.needs_frames() && self.env.frames.is_none() {
            return Err(Error::config(file, format!("{field}.env.frames"), format!("actor '{:?}' runs the CNN, which needs frames; set env.frames: {{}}", self.actor).to_lowercase()));
        }
        if self.total_steps == 0 {
            return Err(Error::config(file, format!("{field}.total_steps"), "must be positive"));
        }
        if self.workers == 0 {
            return Err(Error::config(file, format!("{field}.workers"), "must be at least 1"));
        }
        if self.checkpoint_every == 0 {
            return Err(Error::config(file, format!("{field}.checkpoint_every"), "must be at least 1"));
        }
        Ok(())
    }
}

/// How a run was started, saved as `run.json` so that `--resume` rebuilds it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// The config given (a path or a built-in name).
    pub config: String,
    /// `--set` overrides, in order.
    pub overrides: Vec<String>,
    /// The stage (1 or 2).
    pub stage: u8,
    /// The run whose checkpoint initialised the `load` groups.
    pub from: Option<PathBuf>,
}

impl RunInfo {
    /// Reads the `run.json` of a run folder.
    pub fn load(run: &Path) -> Result<RunInfo> {
        let path = run.join("run.json");
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
        serde_json::from_str(&text).map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))
    }
}

/// The latest checkpoint of a run folder.
pub fn latest_checkpoint(run: &Path) -> PathBuf {
    run.join(LATEST)
}

/// Everything needed to start a run.
#[derive(Debug, Clone)]
pub struct TrainOptions {
    /// How the run is built.
    pub info: RunInfo,
    /// The run folder.
    pub out: PathBuf,
    /// Continue the run in `out` from its last checkpoint.
    pub resume: bool,
    /// The groundrl binary, for env worker processes (None: all envs in this process).
    pub worker_exe: Option<PathBuf>,
}

/// One line of `metrics.jsonl`: CleanRL's scalar keys plus the thesis' terms.
pub type Metrics = BTreeMap<String, serde_json::Value>;

/// What the trainer publishes after each update.
#[derive(Debug, Clone)]
pub enum Event {
    /// An update finished, with its metrics line.
    Update(Metrics),
    /// A checkpoint was written.
    Checkpoint(PathBuf),
    /// Training is paused.
    Paused,
    /// New proxies are in use, for this many predicates.
    ProxiesReloaded(usize),
    /// New proxies could not be loaded; the previous ones stay.
    ProxiesRejected(String),
    /// Training goes on.
    Resumed,
    /// Training ended (all steps done or stopped).
    Finished,
    /// Training failed.
    Failed(String),
}

/// Heavy data for views, replaced after every update (latest wins).
#[derive(Debug, Clone, Default)]
pub struct Snapshot {
    /// The update it belongs to.
    pub update: usize,
    /// β of env 0 over its current episode.
    pub beta_trace: Vec<f32>,
    /// Clause texts and weights of the policy program.
    pub policy_weights: Vec<(String, f32)>,
    /// Clause texts and weights of the blending program.
    pub blender_weights: Vec<(String, f32)>,
    /// Per learned predicate (over the scene of env 0): the learned valuation, its proxy (when
    /// the aligner has one) and BlendRL's hand-crafted valuation (when one exists).
    pub concepts: Vec<Concept>,
    /// Env 0's current screen.
    pub frame: Option<Frame>,
}

/// The heatmaps of one spatial predicate (Fig. 5.1).
#[derive(Debug, Clone)]
pub struct Concept {
    /// The predicate.
    pub predicate: String,
    /// The learned valuation.
    pub learned: Heatmap,
    /// Its proxy.
    pub proxy: Option<Heatmap>,
    /// The hand-crafted valuation.
    pub handcrafted: Option<Heatmap>,
}

/// One env's screen with its objects and the agent's last action.
#[derive(Debug, Clone)]
pub struct Frame {
    /// RGB pixels, [210, 160, 3] row-major.
    pub rgb: Vec<u8>,
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// The objects on it.
    pub objects: Vec<crate::objects::GameObject>,
    /// The ALE action taken last.
    pub action: Option<usize>,
    /// β at that step.
    pub beta: Option<f32>,
}

/// Rollout buffers, time-major ([steps][envs]).
struct Rollout {
    states: Vec<f32>,
    frames: Vec<u8>,
    actions: Vec<u32>,
    logprobs: Vec<f32>,
    rewards: Vec<f32>,
    dones: Vec<f32>,
    values: Vec<f32>,
    betas: Vec<f32>,
}

/// The PPO trainer of one run.
pub struct Trainer {
    /// The resolved config.
    pub config: Config,
    /// The stage being trained.
    pub stage: StageSpec,
    /// The stage number.
    pub stage_number: u8,
    /// The agent.
    pub agent: Agent,
    aligners: Vec<(Role, ConceptAligner)>,
    optimizer: Adam,
    trainable: Vec<Var>,
    envs: VecEnv,
    rng: SplitMix64,
    next_state: Vec<f32>,
    next_frames: Vec<u8>,
    next_done: Vec<f32>,
    /// PPO updates done.
    pub update: usize,
    /// Agent steps done, summed over envs.
    pub global_step: u64,
    out: PathBuf,
    beta_trace: Vec<f32>,
    last_action: Option<usize>,
    started: Instant,
    steps_at_start: u64,
    device: Device,
}

const LATEST: &str = "checkpoints/latest.safetensors";
/// Heatmap resolution of snapshots: 4×6 scene points per cell.
const HEATMAP_COLS: usize = 40;
const HEATMAP_ROWS: usize = 35;

impl Trainer {
    /// Creates a run in `opts.out` (or continues it with `opts.resume`).
    pub fn new(opts: &TrainOptions) -> Result<Trainer> {
        let device = Device::Cpu;
        let out = opts.out.clone();
        let info = if opts.resume { RunInfo::load(&out)? } else { opts.info.clone() };
        let config = Config::load_with_overrides(&info.config, &info.overrides)?;
        // Config::from_spec has checked `ppo` and both stages.
        let stage = config.stage(info.stage)?.clone();
        let ppo_spec = &config.spec.ppo;
        let yaml = config.to_yaml()?;
        if opts.resume {
            let saved = std::fs::read_to_string(out.join("config.yaml")).map_err(|e| Error::io(out.join("config.yaml"), e))?;
            if saved != yaml {
                return Err(Error::Invalid(format!(
                    "the config {} resolves differently than when the run in {} started; resume with the config it was started with",
                    info.config,
                    out.display()
                )));
            }
        } else {
            if out.join(LATEST).exists() {
                return Err(Error::Invalid(format!("{} already holds a run; continue it with --resume or choose another --out", out.display())));
            }
            std::fs::create_dir_all(out.join("checkpoints")).map_err(|e| Error::io(&out, e))?;
            write_atomic(&out.join("run.json"), serde_json::to_string_pretty(&info).unwrap_or_default().as_bytes())?;
            write_atomic(&out.join("config.yaml"), yaml.as_bytes())?;
            std::fs::write(out.join("metrics.jsonl"), b"").map_err(|e| Error::io(out.join("metrics.jsonl"), e))?;
        }
        let agent = Agent::new(&config, stage.actor, ppo_spec.seed, &device)?;
        if !opts.resume && !stage.load.is_empty() {
            let from = info.from.as_ref().ok_or_else(|| {
                Error::Invalid(format!("stage {} loads {} from an earlier run: give it with --from RUN", info.stage, stage.load.join(", ")))
            })?;
            let groups: Vec<(&str, &candle_nn::VarMap)> = agent.groups().into_iter().filter(|(g, _)| stage.load.iter().any(|l| l == g)).collect();
            checkpoint::load(&from.join(LATEST), &config, &groups, &device)?;
        }
        let mut aligners = Vec::new();
        let trainable_groups = agent.trainable(&stage.freeze);
        let trains = |g: &str| trainable_groups.iter().any(|(n, _)| n == g);
        if trains("valuations") {
            aligners.push((Role::Policy, ConceptAligner::from_config(&config, &agent.policy.valuations, &device, DType::F32)?));
        }
        if let (Some(b), true) = (&agent.blender, trains("blender_valuations")) {
            aligners.push((Role::Blending, ConceptAligner::from_config(&config, &b.valuations, &device, DType::F32)?));
        }
        // An aligner without proxies aligns nothing (Eq. 4.8 averages over proxied predicates).
        aligners.retain(|(_, a)| a.predicates().next().is_some());
        let warmup = config.spec.aligner.warmup_steps;
        if warmup > 0 && !opts.resume {
            for (role, aligner) in &aligners {
                let module = agent.module(*role);
                if let Some(m) = module {
                    let loss = aligner.fit(&m.valuations, warmup, config.spec.aligner.warmup_lr)?;
                    tracing::info!("fitted the {role:?} valuations to their proxies for {warmup} steps: L_CA {loss:?}");
                }
            }
        }
        let trainable: Vec<Var> = trainable_groups.iter().flat_map(|(_, v)| v.iter().cloned()).collect();
        let optimizer = Adam::new(trainable_groups, ppo_spec.lr, ppo_spec.adam_eps)?;
        let game = config.game()?;
        let workers = match (&opts.worker_exe, stage.workers) {
            (Some(exe), k) if k > 1 => Workers::Processes { count: k, exe: exe.clone() },
            _ => Workers::InProcess,
        };
        let mut envs = VecEnv::new(game, &stage.env, &config.layout, &config.spec.objects, ppo_spec.envs, ppo_spec.seed, &workers)?;
        // A resumed run restores every env's state instead of starting new episodes.
        let first = if opts.resume { Vec::new() } else { envs.reset()? };
        let mut trainer = Trainer {
            stage_number: info.stage,
            agent,
            aligners,
            optimizer,
            trainable,
            envs,
            rng: SplitMix64::new(ppo_spec.seed ^ 0x5A3F_11E5),
            next_state: Vec::new(),
            next_frames: Vec::new(),
            next_done: vec![0.0; ppo_spec.envs],
            update: 0,
            global_step: 0,
            out,
            beta_trace: Vec::new(),
            last_action: None,
            started: Instant::now(),
            steps_at_start: 0,
            device,
            stage,
            config,
        };
        if opts.resume {
            trainer.restore()?;
        } else {
            trainer.observe(&first);
        }
        Ok(trainer)
    }

    /// The run folder.
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// The number of updates of the whole stage.
    pub fn total_updates(&self) -> usize {
        let batch = self.config.spec.ppo.batch_size() as u64;
        (self.stage.total_steps / batch).max(1) as usize
    }

    /// Whether all updates are done.
    pub fn finished(&self) -> bool {
        self.update >= self.total_updates()
    }

    fn observe(&mut self, outputs: &[EnvOutput]) {
        self.next_state = outputs.iter().flat_map(|o| o.state.iter().copied()).collect();
        self.next_frames = outputs.iter().flat_map(|o| o.frames.iter().flatten().copied()).collect();
    }

    fn state_tensor(&self, states: &[f32], n: usize) -> Result<Tensor> {
        let rows = self.config.layout.num_rows();
        Ok(Tensor::from_slice(states, (n, rows, FEATURES), &self.device)?)
    }

    fn frame_tensor(&self, frames: &[u8], n: usize) -> Result<Option<Tensor>> {
        if !self.agent.mode.needs_frames() {
            return Ok(None);
        }
        let [c, h, w] = FRAME_SHAPE;
        Ok(Some(Tensor::from_slice(frames, (n, c, h, w), &self.device)?))
    }

    /// One PPO update: anneal the learning rate, collect a rollout, compute GAE, optimise the
    /// clipped objective with the concept-alignment term (Eq. 4.9), log and checkpoint.
    pub fn step(&mut self) -> Result<Metrics> {
        let spec = self.config.spec.ppo.clone();
        let n = spec.envs;
        let updates = self.total_updates();
        self.update += 1;
        let lr = if spec.anneal_lr { ppo::anneal(spec.lr, self.update, updates) } else { spec.lr };
        self.optimizer.set_lr(lr);

        // Rollout.
        let t_rollout = Instant::now();
        let (ro, episodes) = self.collect_rollout()?;
        let rollout_s = t_rollout.elapsed().as_secs_f64();

        // Bootstrap and GAE.
        let state = self.state_tensor(&self.next_state, n)?;
        let frames = self.frame_tensor(&self.next_frames, n)?;
        let next_value: Vec<f32> = self.agent.forward(&state, frames.as_ref())?.value.to_vec1()?;
        let (advantages, returns) =
            ppo::gae(&ro.rewards, &ro.values, &ro.dones, &next_value, &self.next_done, n, spec.gamma as f32, spec.gae_lambda as f32)?;

        // Optimise.
        let t_learn = Instant::now();
        let ca_coef = self.aligners.first().map_or(0.0, |(_, a)| a.coefficient(self.global_step, self.stage.total_steps));
        let (sums, clipfrac) = self.optimise(&ro, &advantages, &returns, ca_coef)?;
        let learn_s = t_learn.elapsed().as_secs_f64();

        let mut m = Metrics::new();
        let num = |x: f64| serde_json::Value::from(if x.is_finite() { Some(x) } else { None });
        m.insert("update".into(), self.update.into());
        m.insert("global_step".into(), self.global_step.into());
        m.insert("stage".into(), self.stage_number.into());
        let elapsed = self.started.elapsed().as_secs_f64();
        m.insert("charts/SPS".into(), num((self.global_step - self.steps_at_start) as f64 / elapsed.max(1e-9)));
        m.insert("charts/elapsed_s".into(), num(elapsed));
        m.insert("charts/rollout_s".into(), num(rollout_s));
        m.insert("charts/learn_s".into(), num(learn_s));
        m.insert("charts/learning_rate".into(), num(lr));
        m.insert("charts/episodes".into(), episodes.len().into());
        let mean = |f: &dyn Fn(&EpisodeStats) -> f64| {
            if episodes.is_empty() {
                serde_json::Value::Null
            } else {
                num(episodes.iter().map(f).sum::<f64>() / episodes.len() as f64)
            }
        };
        m.insert("charts/episodic_return".into(), mean(&|e| e.game_return));
        m.insert("charts/episodic_reward".into(), mean(&|e| e.reward));
        m.insert("charts/episodic_length".into(), mean(&|e| f64::from(e.length)));
        m.insert("charts/goals".into(), mean(&|e| f64::from(e.goals)));
        if self.config.game()? == crate::objects::Game::Seaquest {
            m.insert("charts/divers".into(), mean(&|e| f64::from(e.divers)));
        }
        m.insert("charts/blend_beta".into(), num(ro.betas.iter().map(|&b| f64::from(b)).sum::<f64>() / ro.betas.len() as f64));
        for (k, v) in sums {
            m.insert(k.into(), num(v));
        }
        m.insert("losses/clipfrac".into(), num(clipfrac));
        m.insert("losses/explained_variance".into(), num(ppo::explained_variance(&ro.values, &returns)?));
        m.insert("losses/concept_alignment_coef".into(), num(if self.aligners.is_empty() { 0.0 } else { ca_coef }));
        m.insert("clause_weights/policy".into(), self.agent.policy.clause_weights()?.into());
        if let Some(b) = &self.agent.blender {
            m.insert("clause_weights/blender".into(), b.clause_weights()?.into());
        }
        append_line(&self.out.join("metrics.jsonl"), &serde_json::to_string(&m).unwrap_or_default())?;
        if self.update.is_multiple_of(self.stage.checkpoint_every) || self.finished() {
            self.checkpoint()?;
        }
        Ok(m)
    }

    /// `ppo.epochs` passes over the rollout in shuffled minibatches, each one Adam step on the
    /// clipped objective plus c_CA(t)·L_CA (Eq. 4.9); returns the mean of each loss term over
    /// the minibatches and the mean clip fraction.
    fn optimise(&mut self, ro: &Rollout, advantages: &[f32], returns: &[f32], ca_coef: f64) -> Result<(BTreeMap<&'static str, f64>, f64)> {
        let spec = self.config.spec.ppo.clone();
        let batch = spec.envs * spec.steps;
        let mb = spec.minibatch_size();
        let mut sums: BTreeMap<&str, f64> = BTreeMap::new();
        let mut clipfracs = Vec::new();
        let mut count = 0.0;
        let mut indices: Vec<usize> = (0..batch).collect();
        for _epoch in 0..spec.epochs {
            shuffle(&mut indices, &mut self.rng);
            for chunk in indices.chunks(mb) {
                let m = chunk.len();
                let gather = |v: &[f32]| -> Vec<f32> { chunk.iter().map(|&i| v[i]).collect() };
                let (state, frames) = self.minibatch_inputs(ro, chunk)?;
                let out = self.agent.forward(&state, frames.as_ref())?;
                let actions = Tensor::from_vec(chunk.iter().map(|&i| ro.actions[i]).collect::<Vec<u32>>(), m, &self.device)?;
                let new_logp = ppo::log_prob(&out.probs, &actions)?;
                let old_logp = Tensor::from_vec(gather(&ro.logprobs), m, &self.device)?;
                let mut adv = Tensor::from_vec(gather(advantages), m, &self.device)?;
                if spec.norm_adv && m > 1 {
                    adv = ppo::normalize_advantages(&adv)?;
                }
                let pg = ppo::policy_loss(&new_logp, &old_logp, &adv, spec.clip)?;
                let old_v = Tensor::from_vec(gather(&ro.values), m, &self.device)?;
                let ret = Tensor::from_vec(gather(returns), m, &self.device)?;
                let v_loss = ppo::value_loss(&out.value, &old_v, &ret, spec.clip, spec.clip_vloss)?;
                let entropy = ppo::categorical_entropy(&out.probs)?.mean_all()?;
                let blend_entropy = out.blend_entropy.mean_all()?;
                let mut loss = ((&pg.loss - (&entropy * spec.ent_coef)?)? - (&blend_entropy * spec.blend_ent_coef)?)?;
                loss = (loss + (&v_loss * spec.vf_coef)?)?;
                let mut ca_total = 0.0;
                for (role, aligner) in &self.aligners {
                    let module = self.agent.module(*role);
                    if let Some(ca) = module.map(|m| aligner.loss(&m.valuations)).transpose()?.flatten() {
                        ca_total += f64::from(ca.to_scalar::<f32>()?);
                        loss = (loss + (ca * ca_coef)?)?;
                    }
                }
                let mut grads = loss.backward()?;
                let norm = ppo::clip_grad_norm(&mut grads, &self.trainable, spec.max_grad_norm)?;
                self.optimizer.step(&grads)?;
                for (k, v) in [
                    ("losses/policy_loss", pg.loss.to_scalar::<f32>()? as f64),
                    ("losses/value_loss", v_loss.to_scalar::<f32>()? as f64),
                    ("losses/entropy", entropy.to_scalar::<f32>()? as f64),
                    ("losses/blend_entropy", blend_entropy.to_scalar::<f32>()? as f64),
                    ("losses/concept_alignment", ca_total),
                    ("losses/approx_kl", pg.approx_kl),
                    ("losses/grad_norm", norm),
                ] {
                    *sums.entry(k).or_insert(0.0) += v;
                }
                clipfracs.push(pg.clipfrac);
                count += 1.0;
            }
        }
        let sums = sums.into_iter().map(|(k, v)| (k, v / count)).collect();
        Ok((sums, clipfracs.iter().sum::<f64>() / clipfracs.len().max(1) as f64))
    }

    /// The states (and frames) of the rollout entries `chunk` as tensors.
    fn minibatch_inputs(&self, ro: &Rollout, chunk: &[usize]) -> Result<(Tensor, Option<Tensor>)> {
        let row = self.config.layout.num_rows() * FEATURES;
        let frame_len = FRAME_SHAPE.iter().product::<usize>();
        let states: Vec<f32> = chunk.iter().flat_map(|&i| ro.states[i * row..(i + 1) * row].iter().copied()).collect();
        let frames: Vec<u8> = if self.agent.mode.needs_frames() {
            chunk.iter().flat_map(|&i| ro.frames[i * frame_len..(i + 1) * frame_len].iter().copied()).collect()
        } else {
            Vec::new()
        };
        Ok((self.state_tensor(&states, chunk.len())?, self.frame_tensor(&frames, chunk.len())?))
    }

    /// Steps every env `ppo.steps` times with actions sampled from the agent (no gradients are
    /// used), storing what PPO needs; returns the rollout and the episodes that ended in it.
    fn collect_rollout(&mut self) -> Result<(Rollout, Vec<EpisodeStats>)> {
        let (n, t_max) = (self.config.spec.ppo.envs, self.config.spec.ppo.steps);
        let rows = self.config.layout.num_rows();
        let frame_len = FRAME_SHAPE.iter().product::<usize>();
        let mut ro = Rollout {
            states: Vec::with_capacity(t_max * n * rows * FEATURES),
            frames: Vec::with_capacity(if self.agent.mode.needs_frames() { t_max * n * frame_len } else { 0 }),
            actions: Vec::with_capacity(t_max * n),
            logprobs: Vec::with_capacity(t_max * n),
            rewards: Vec::with_capacity(t_max * n),
            dones: Vec::with_capacity(t_max * n),
            values: Vec::with_capacity(t_max * n),
            betas: Vec::with_capacity(t_max * n),
        };
        let mut episodes = Vec::new();
        for _ in 0..t_max {
            let state = self.state_tensor(&self.next_state, n)?;
            let frames = self.frame_tensor(&self.next_frames, n)?;
            let out = self.agent.forward(&state, frames.as_ref())?;
            let probs: Vec<Vec<f32>> = out.probs.to_vec2()?;
            let actions = sample_actions(&probs, &mut self.rng);
            let values: Vec<f32> = out.value.to_vec1()?;
            let betas: Vec<f32> = out.beta.to_vec1()?;
            ro.states.extend_from_slice(&self.next_state);
            ro.frames.extend_from_slice(&self.next_frames);
            ro.dones.extend_from_slice(&self.next_done);
            for (e, &a) in actions.iter().enumerate() {
                ro.actions.push(a as u32);
                ro.logprobs.push(probs[e][a].max(1e-8).ln());
            }
            ro.values.extend_from_slice(&values);
            ro.betas.extend_from_slice(&betas);
            self.beta_trace.push(betas[0]);
            self.last_action = actions.first().copied();
            let outputs = self.envs.step(&actions)?;
            self.global_step += n as u64;
            for (e, o) in outputs.iter().enumerate() {
                ro.rewards.push(o.reward);
                self.next_done[e] = f32::from(u8::from(o.terminated || o.truncated));
                if let Some(ep) = &o.episode {
                    episodes.push(ep.clone());
                    if e == 0 {
                        self.beta_trace.clear();
                    }
                }
            }
            self.observe(&outputs);
        }
        Ok((ro, episodes))
    }

    /// Re-reads the proxies of the config's `aligner.proxies` for every aligned program; all
    /// or nothing: on error the previous proxies stay. Returns the number of aligned predicates.
    pub fn reload_proxies(&mut self) -> Result<usize> {
        let mut fresh = Vec::with_capacity(self.aligners.len());
        for (role, _) in &self.aligners {
            let module = self.agent.module(*role);
            if let Some(m) = module {
                fresh.push((*role, ConceptAligner::from_config(&self.config, &m.valuations, &self.device, DType::F32)?));
            }
        }
        self.aligners = fresh;
        Ok(self.aligners.iter().map(|(_, a)| a.predicates().count()).sum())
    }

    /// Writes `checkpoints/latest.safetensors` atomically.
    pub fn checkpoint(&mut self) -> Result<PathBuf> {
        let opt_state = self.optimizer.state()?;
        let mut groups = self.agent.groups();
        groups.push(("optimizer", &opt_state));
        let envs = self.envs.snapshot()?.to_bytes();
        let state_bytes: Vec<u8> = self.next_state.iter().flat_map(|x| x.to_le_bytes()).collect();
        let done_bytes: Vec<u8> = self.next_done.iter().flat_map(|x| x.to_le_bytes()).collect();
        let blobs: Vec<(&str, &[u8])> =
            vec![("envs", &envs), ("next_state", &state_bytes), ("next_frames", &self.next_frames), ("next_done", &done_bytes)];
        let mut extra = BTreeMap::new();
        extra.insert("update".into(), self.update.to_string());
        extra.insert("global_step".into(), self.global_step.to_string());
        extra.insert("rng".into(), self.rng.state().to_string());
        extra.insert("stage".into(), self.stage_number.to_string());
        let path = self.out.join(LATEST);
        checkpoint::save_with_blobs(&path, &self.config, &groups, &extra, &blobs)?;
        Ok(path)
    }

    fn restore(&mut self) -> Result<()> {
        let path = self.out.join(LATEST);
        let opt_state = self.optimizer.state()?;
        let mut groups = self.agent.groups();
        groups.push(("optimizer", &opt_state));
        let loaded = checkpoint::load(&path, &self.config, &groups, &self.device)?;
        drop(groups);
        let file = path.display().to_string();
        let bad = |what: &str| Error::Checkpoint { file: file.clone(), message: format!("lacks a readable {what}") };
        let number = |key: &str| loaded.extra.get(key).and_then(|v| v.parse::<u64>().ok()).ok_or_else(|| bad(key));
        self.update = number("update")? as usize;
        self.global_step = number("global_step")?;
        self.steps_at_start = self.global_step;
        self.rng = SplitMix64::new(number("rng")?);
        self.optimizer.load_state(&opt_state)?;
        let blob = |name: &str| loaded.blobs.get(name).ok_or_else(|| bad(name));
        let snapshot = VecEnvSnapshot::from_bytes(blob("envs")?)?;
        self.envs.restore(&snapshot)?;
        let floats = |b: &[u8]| b.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect::<Vec<f32>>();
        self.next_state = floats(blob("next_state")?);
        self.next_done = floats(blob("next_done")?);
        self.next_frames = blob("next_frames")?.clone();
        let rows = self.config.layout.num_rows() * FEATURES * self.config.spec.ppo.envs;
        if self.next_state.len() != rows || self.next_done.len() != self.config.spec.ppo.envs {
            return Err(bad("env state of the right size"));
        }
        truncate_metrics(&self.out.join("metrics.jsonl"), self.update)?;
        Ok(())
    }

    /// Heavy view data of the current state (heatmaps over env 0's scene, weights, β trace).
    pub fn snapshot(&self) -> Result<Snapshot> {
        let rows = self.config.layout.num_rows();
        let scene = Tensor::from_slice(&self.next_state[..rows * FEATURES], (rows, FEATURES), &self.device)?;
        let mut concepts = Vec::new();
        for role in [Role::Policy, Role::Blending] {
            let Some(module) = self.agent.module(role) else { continue };
            let set = &module.valuations;
            let aligner = self.aligners.iter().find(|(r, _)| *r == role).map(|(_, a)| a);
            for (name, _) in set.learned() {
                let Some(v) = set.get(name) else { continue };
                let block = module.ground.extensional.iter().find(|b| b.name == name);
                let proxy = match (aligner.and_then(|a| a.target(name).map(|t| (a.k(), t))), block) {
                    (Some((k, target)), Some(block)) => {
                        let grid = ProxyGrid::new(k, target.to_dtype(DType::F32)?.to_vec1()?, &self.device)?;
                        let g = standalone_valuation(block, Standalone::Proxy(grid, "proxy".into()), &self.device)?;
                        Some(heatmap(&g, set.context(), &scene, HEATMAP_COLS, HEATMAP_ROWS)?)
                    }
                    _ => None,
                };
                let handcrafted = match block {
                    Some(block) => match standalone_valuation(block, Standalone::HandCrafted, &self.device) {
                        Ok(g) => Some(heatmap(&g, set.context(), &scene, HEATMAP_COLS, HEATMAP_ROWS)?),
                        Err(_) => None,
                    },
                    None => None,
                };
                concepts.push(Concept {
                    predicate: name.to_string(),
                    learned: heatmap(v, set.context(), &scene, HEATMAP_COLS, HEATMAP_ROWS)?,
                    proxy,
                    handcrafted,
                });
            }
        }
        let frame = match self.envs.view_first() {
            Ok((rgb, objects)) => Some(Frame {
                rgb,
                width: crate::emulator::SCREEN_WIDTH,
                height: crate::emulator::SCREEN_HEIGHT,
                objects,
                action: self.last_action,
                beta: self.beta_trace.last().copied(),
            }),
            Err(_) => None,
        };
        let weights = |m: &crate::logic_policy::LogicModule| -> Result<Vec<(String, f32)>> {
            Ok(m.clause_texts().into_iter().zip(m.clause_weights()?).collect())
        };
        Ok(Snapshot {
            update: self.update,
            beta_trace: self.beta_trace.clone(),
            policy_weights: weights(&self.agent.policy)?,
            blender_weights: match &self.agent.blender {
                Some(b) => weights(b)?,
                None => Vec::new(),
            },
            concepts,
            frame,
        })
    }
}

fn shuffle(v: &mut [usize], rng: &mut SplitMix64) {
    for i in (1..v.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        v.swap(i, j);
    }
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}

fn append_line(path: &Path, line: &str) -> Result<()> {
    let mut f = std::fs::OpenOptions::new().create(true).append(true).open(path).map_err(|e| Error::io(path, e))?;
    writeln!(f, "{line}").map_err(|e| Error::io(path, e))?;
    f.flush().map_err(|e| Error::io(path, e))
}

/// Drops the metrics lines written after update `update` (they belong to work a crash lost).
fn truncate_metrics(path: &Path, update: usize) -> Result<()> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let keep: Vec<&str> = text
        .lines()
        .filter(|l| {
            serde_json::from_str::<serde_json::Value>(l)
                .ok()
                .and_then(|v| v.get("update").and_then(|u| u.as_u64()))
                .is_some_and(|u| u as usize <= update)
        })
        .collect();
    let mut body = keep.join("\n");
    if !body.is_empty() {
        body.push('\n');
    }
    write_atomic(path, body.as_bytes())
}

/// Reads a run's `metrics.jsonl`.
pub fn read_metrics(run: &Path) -> Result<Vec<Metrics>> {
    let path = run.join("metrics.jsonl");
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    text.lines()
        .enumerate()
        .map(|(i, l)| serde_json::from_str(l).map_err(|e| Error::Invalid(format!("{}:{}: {e}", path.display(), i + 1))))
        .collect()
}

/// Messages to a running trainer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Pause after the current update.
    Pause,
    /// Go on.
    Resume,
    /// Stop after the current update and write a checkpoint.
    Stop,
    /// Write a checkpoint after the current update.
    Checkpoint,
    /// Re-read the proxies named by the config (e.g. an edited grid file) and align to them
    /// from the next update; a proxy that fails to load keeps the previous ones.
    ReloadProxies,
}

/// A trainer running on a background thread.
pub struct TrainerHandle {
    control: Sender<Control>,
    events: Receiver<Event>,
    latest: Arc<Mutex<Option<Snapshot>>>,
    thread: Option<std::thread::JoinHandle<Result<()>>>,
    /// The run folder.
    pub out: PathBuf,
    /// Updates of the whole stage.
    pub total_updates: usize,
    /// Updates already done when the thread started (non-zero after a resume).
    pub first_update: usize,
    /// Agent steps of the whole stage.
    pub total_steps: u64,
}

/// Builds a trainer (in this thread, so errors surface here) and runs it on a background thread
/// until its stage is done, `max_updates` more updates are done, or it is stopped.
pub fn spawn(opts: &TrainOptions, max_updates: Option<usize>) -> Result<TrainerHandle> {
    let (ctx, crx) = mpsc::channel::<Control>();
    let (etx, erx) = mpsc::channel::<Event>();
    let latest = Arc::new(Mutex::new(None));
    let slot = latest.clone();
    let opts = opts.clone();
    // The emulator and tensors are built on the training thread; a channel reports the outcome.
    let (ready_tx, ready_rx) = mpsc::channel::<Result<(PathBuf, usize, usize, u64)>>();
    let thread = std::thread::Builder::new()
        .name("groundrl-trainer".into())
        .spawn(move || -> Result<()> {
            let mut trainer = match Trainer::new(&opts).and_then(|t| {
                let snap = t.snapshot()?;
                if let Ok(mut s) = slot.lock() {
                    *s = Some(snap);
                }
                Ok(t)
            }) {
                Ok(t) => {
                    let _ = ready_tx.send(Ok((t.out.clone(), t.total_updates(), t.update, t.stage.total_steps)));
                    t
                }
                Err(e) => {
                    let msg = e.to_string();
                    let _ = ready_tx.send(Err(e));
                    return Err(Error::Invalid(msg));
                }
            };
            let result = run_loop(&mut trainer, &crx, &etx, &slot, max_updates);
            match &result {
                Ok(()) => {
                    let _ = etx.send(Event::Finished);
                }
                Err(e) => {
                    let _ = etx.send(Event::Failed(e.to_string()));
                }
            }
            result
        })
        .map_err(|e| Error::Invalid(format!("cannot start the trainer thread: {e}")))?;
    let (out, total_updates, first_update, total_steps) = ready_rx
        .recv()
        .map_err(|_| Error::Invalid("the trainer thread ended before it started".into()))??;
    Ok(TrainerHandle { control: ctx, events: erx, latest, thread: Some(thread), out, total_updates, first_update, total_steps })
}

fn run_loop(
    trainer: &mut Trainer,
    control: &Receiver<Control>,
    events: &Sender<Event>,
    slot: &Arc<Mutex<Option<Snapshot>>>,
    max_updates: Option<usize>,
) -> Result<()> {
    let stop_at = max_updates.map(|m| trainer.update + m);
    let publish = |t: &Trainer| -> Result<()> {
        let snap = t.snapshot()?;
        if let Ok(mut s) = slot.lock() {
            *s = Some(snap);
        }
        Ok(())
    };
    let mut paused = false;
    loop {
        if trainer.finished() || stop_at.is_some_and(|s| trainer.update >= s) {
            if !trainer.update.is_multiple_of(trainer.stage.checkpoint_every) {
                let path = trainer.checkpoint()?;
                let _ = events.send(Event::Checkpoint(path));
            }
            return Ok(());
        }
        let msg = if paused { control.recv().ok().or(Some(Control::Stop)) } else {
            match control.try_recv() {
                Ok(c) => Some(c),
                Err(TryRecvError::Empty) => None,
                Err(TryRecvError::Disconnected) => Some(Control::Stop),
            }
        };
        match msg {
            Some(Control::Stop) => {
                let path = trainer.checkpoint()?;
                let _ = events.send(Event::Checkpoint(path));
                return Ok(());
            }
            Some(Control::Pause) => {
                if !paused {
                    paused = true;
                    let _ = events.send(Event::Paused);
                }
                continue;
            }
            Some(Control::Resume) if paused => {
                paused = false;
                let _ = events.send(Event::Resumed);
            }
            Some(Control::Resume) => {}
            Some(Control::Checkpoint) => {
                let path = trainer.checkpoint()?;
                let _ = events.send(Event::Checkpoint(path));
                continue;
            }
            Some(Control::ReloadProxies) => {
                match trainer.reload_proxies() {
                    Ok(n) => {
                        let _ = events.send(Event::ProxiesReloaded(n));
                    }
                    Err(e) => {
                        let _ = events.send(Event::ProxiesRejected(e.to_string()));
                    }
                }
                continue;
            }
            None => {}
        }
        if paused {
            continue;
        }
        let metrics = trainer.step()?;
        // The snapshot first, so that a view seeing the update also sees its snapshot.
        publish(trainer)?;
        if trainer.update.is_multiple_of(trainer.stage.checkpoint_every) {
            let _ = events.send(Event::Checkpoint(trainer.out.join(LATEST)));
        }
        let _ = events.send(Event::Update(metrics));
    }
}

impl TrainerHandle {
    /// Pauses after the current update.
    pub fn pause(&self) {
        let _ = self.control.send(Control::Pause);
    }

    /// Resumes a paused trainer.
    pub fn resume(&self) {
        let _ = self.control.send(Control::Resume);
    }

    /// Asks for a checkpoint after the current update.
    pub fn save_checkpoint(&self) {
        let _ = self.control.send(Control::Checkpoint);
    }

    /// Asks the trainer to re-read its proxies (see [`Control::ReloadProxies`]).
    pub fn reload_proxies(&self) {
        let _ = self.control.send(Control::ReloadProxies);
    }

    /// Asks the trainer to stop after the current update (a checkpoint is written).
    pub fn stop(&self) {
        let _ = self.control.send(Control::Stop);
    }

    /// The next event, waiting at most `timeout`.
    pub fn next_event(&self, timeout: std::time::Duration) -> Option<Event> {
        self.events.recv_timeout(timeout).ok()
    }

    /// All events that arrived so far.
    pub fn events(&self) -> Vec<Event> {
        self.events.try_iter().collect()
    }

    /// The latest heavy snapshot (heatmaps, weights, β trace).
    pub fn snapshot(&self) -> Option<Snapshot> {
        self.latest.lock().ok().and_then(|s| s.clone())
    }

    /// Waits for the thread to end and returns its outcome.
    pub fn join(mut self) -> Result<()> {
        match self.thread.take() {
            Some(t) => t.join().map_err(|_| Error::Invalid("the trainer thread panicked".into()))?,
            None => Ok(()),
        }
    }
}

/// Training speed beside the speed of its environments alone (`groundrl bench train`).
#[derive(Debug, Clone, Serialize)]
pub struct TrainBench {
    /// The stage.
    pub stage: u8,
    /// Envs and processes stepping them.
    pub envs: usize,
    /// Processes stepping envs.
    pub workers: usize,
    /// Updates timed.
    pub updates: usize,
    /// Agent steps per second of training (rollout with the agent, and the PPO update).
    pub train_sps: f64,
    /// Agent steps per second of the same vector env stepped with random actions, in the same run.
    pub env_sps: f64,
    /// train_sps / env_sps.
    pub ratio: f64,
    /// Seconds per update spent in the rollout (envs and agent forward passes).
    pub rollout_s: f64,
    /// Seconds per update spent optimising.
    pub learn_s: f64,
}

/// Times `updates` PPO updates of a run in `opts.out` (which should be a scratch folder), then
/// the same vector env alone for as many agent steps; the two share the machine in one run.
pub fn bench(opts: &TrainOptions, updates: usize) -> Result<TrainBench> {
    let mut trainer = Trainer::new(opts)?;
    let t = Instant::now();
    let (mut rollout_s, mut learn_s) = (0.0, 0.0);
    for _ in 0..updates.max(1) {
        let m = trainer.step()?;
        rollout_s += m.get("charts/rollout_s").and_then(|v| v.as_f64()).unwrap_or(0.0);
        learn_s += m.get("charts/learn_s").and_then(|v| v.as_f64()).unwrap_or(0.0);
    }
    let train_s = t.elapsed().as_secs_f64();
    let steps = trainer.global_step;
    let n = trainer.config.spec.ppo.envs;
    let mut rng = SplitMix64::new(7);
    let t = Instant::now();
    for _ in 0..(steps / n as u64) {
        let actions: Vec<usize> = (0..n).map(|_| (rng.next_u64() % 18) as usize).collect();
        trainer.envs.step(&actions)?;
    }
    let env_s = t.elapsed().as_secs_f64();
    let updates = updates.max(1);
    let (train_sps, env_sps) = (steps as f64 / train_s, steps as f64 / env_s);
    Ok(TrainBench {
        stage: trainer.stage_number,
        envs: n,
        workers: trainer.stage.workers,
        updates,
        train_sps,
        env_sps,
        ratio: train_sps / env_sps,
        rollout_s: rollout_s / updates as f64,
        learn_s: learn_s / updates as f64,
    })
}
