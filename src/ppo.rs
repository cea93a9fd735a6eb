//! The PPO core (thesis Sections 2.1.3–2.1.4, BlendRL's CleanRL-style loop): generalised advantage
//! estimation (GAE, Eq. 2.13), the clipped surrogate objective (Eq. 2.18) with CleanRL's clipped
//! value loss, the action entropy and the blending entropy of Eq. 4.3, linear learning-rate
//! annealing, global gradient-norm clipping, and an Adam optimiser whose moments can be saved in
//! and restored from a checkpoint.
//!
//! Names follow CleanRL's `ppo_atari.py` (`logratio`, `ratio`, `pg_loss1`, `pg_loss2`,
//! `v_loss_clipped`, `approx_kl`, `clipfrac`, `explained_var`). Rollout buffers are time-major,
//! `[steps][envs]` flattened to index `t·envs + e`, and `dones[t]` is the done flag stored with the
//! observation of step t, as in CleanRL. The loss functions take candle tensors and return tensors
//! that carry gradients; the logged statistics are plain numbers computed without gradient.

use std::collections::{BTreeMap, BTreeSet, HashSet};

use candle_core::backprop::GradStore;
use candle_core::{DType, Device, Tensor, Var};
use candle_nn::VarMap;
use serde::{Deserialize, Serialize};

use crate::error::{check_shape, Error, Result};

/// The PPO settings (BlendRL's `train_blenderl.py` defaults, Section 6.1 of the reference).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpoSpec {
    /// Number of parallel environments (`num_envs`).
    #[serde(default = "default_envs")]
    pub envs: usize,
    /// Rollout length per environment and update (`num_steps`).
    #[serde(default = "default_steps")]
    pub steps: usize,
    /// Minibatches per epoch (`num_minibatches`); must divide `envs · steps`.
    #[serde(default = "default_minibatches")]
    pub minibatches: usize,
    /// Passes over the rollout per update (`update_epochs`).
    #[serde(default = "default_epochs")]
    pub epochs: usize,
    /// Discount factor γ.
    #[serde(default = "default_gamma")]
    pub gamma: f64,
    /// GAE parameter λ (Eq. 2.13).
    #[serde(default = "default_gae_lambda")]
    pub gae_lambda: f64,
    /// Clipping range ε of the ratio (Eq. 2.18) and of the value change (`clip_coef`).
    #[serde(default = "default_clip")]
    pub clip: f64,
    /// Whether the value loss is clipped as in CleanRL.
    #[serde(default = "default_true")]
    pub clip_vloss: bool,
    /// Weight of the value loss (`vf_coef`).
    #[serde(default = "default_vf_coef")]
    pub vf_coef: f64,
    /// Weight c_AE of the action entropy bonus (`ent_coef`).
    #[serde(default = "default_ent_coef")]
    pub ent_coef: f64,
    /// Weight c_BE of the blending entropy bonus (`blend_ent_coef`, Eq. 4.3).
    #[serde(default = "default_blend_ent_coef")]
    pub blend_ent_coef: f64,
    /// Maximum global L2 norm of the gradient (`max_grad_norm`).
    #[serde(default = "default_max_grad_norm")]
    pub max_grad_norm: f64,
    /// Adam learning rate at the first update.
    #[serde(default = "default_lr")]
    pub lr: f64,
    /// Linear decay of the learning rate to 0 over the run, applied to every parameter group
    /// (BlendRL anneals only the CNN's group; we do not copy that quirk).
    #[serde(default = "default_true")]
    pub anneal_lr: bool,
    /// Adam's ε.
    #[serde(default = "default_adam_eps")]
    pub adam_eps: f64,
    /// Whether advantages are normalised per minibatch.
    #[serde(default = "default_true")]
    pub norm_adv: bool,
    /// Seed of the run (environments are seeded with `seed + i`).
    #[serde(default = "default_seed")]
    pub seed: u64,
}

fn default_envs() -> usize {
    32
}
fn default_steps() -> usize {
    128
}
fn default_minibatches() -> usize {
    4
}
fn default_epochs() -> usize {
    10
}
fn default_gamma() -> f64 {
    0.99
}
fn default_gae_lambda() -> f64 {
    0.95
}
fn default_clip() -> f64 {
    0.1
}
fn default_true() -> bool {
    true
}
fn default_vf_coef() -> f64 {
    0.5
}
fn default_ent_coef() -> f64 {
    0.01
}
fn default_blend_ent_coef() -> f64 {
    0.01
}
fn default_max_grad_norm() -> f64 {
    0.5
}
fn default_lr() -> f64 {
    2.5e-4
}
fn default_adam_eps() -> f64 {
    1e-5
}
fn default_seed() -> u64 {
    0
}

impl Default for PpoSpec {
    fn default() -> Self {
        PpoSpec {
            envs: default_envs(),
            steps: default_steps(),
            minibatches: default_minibatches(),
            epochs: default_epochs(),
            gamma: default_gamma(),
            gae_lambda: default_gae_lambda(),
            clip: default_clip(),
            clip_vloss: true,
            vf_coef: default_vf_coef(),
            ent_coef: default_ent_coef(),
            blend_ent_coef: default_blend_ent_coef(),
            max_grad_norm: default_max_grad_norm(),
            lr: default_lr(),
            anneal_lr: true,
            adam_eps: default_adam_eps(),
            norm_adv: true,
            seed: default_seed(),
        }
    }
}

impl PpoSpec {
    /// Checks the settings, naming the field at fault (`ppo.FIELD`) and what was expected;
    /// `file` is the configuration file they came from.
    pub fn check(&self, file: &str) -> Result<()> {
        let err = |field: &str, message: String| Error::config(file, format!("ppo.{field}"), message);
        for (field, value) in
            [("envs", self.envs), ("steps", self.steps), ("minibatches", self.minibatches), ("epochs", self.epochs)]
        {
            if value == 0 {
                return Err(err(field, "must be at least 1, got 0".into()));
            }
        }
        let batch = self.envs.checked_mul(self.steps).ok_or_else(|| {
            err("steps", format!("envs · steps = {} · {} overflows", self.envs, self.steps))
        })?;
        if !batch.is_multiple_of(self.minibatches) {
            return Err(err(
                "minibatches",
                format!(
                    "must divide the batch envs · steps = {} · {} = {batch}, got {}",
                    self.envs, self.steps, self.minibatches
                ),
            ));
        }
        if self.norm_adv && batch / self.minibatches < 2 {
            return Err(err(
                "minibatches",
                format!(
                    "with norm_adv a minibatch needs at least 2 samples (unbiased std), but {batch} / {} = {}",
                    self.minibatches,
                    batch / self.minibatches
                ),
            ));
        }
        for (field, value) in [("gamma", self.gamma), ("gae_lambda", self.gae_lambda)] {
            if !(0.0..=1.0).contains(&value) {
                return Err(err(field, format!("must lie in [0, 1], got {value}")));
            }
        }
        if !(self.clip.is_finite() && self.clip > 0.0) {
            return Err(err("clip", format!("must be a positive number, got {}", self.clip)));
        }
        for (field, value) in [
            ("vf_coef", self.vf_coef),
            ("ent_coef", self.ent_coef),
            ("blend_ent_coef", self.blend_ent_coef),
            ("adam_eps", self.adam_eps),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(err(field, format!("must be a non-negative number, got {value}")));
            }
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return Err(err("lr", format!("must be a positive number, got {}", self.lr)));
        }
        if !(self.max_grad_norm.is_finite() && self.max_grad_norm > 0.0) {
            return Err(err("max_grad_norm", format!("must be a positive number, got {}", self.max_grad_norm)));
        }
        Ok(())
    }

    /// Samples per update: `envs · steps`.
    pub fn batch_size(&self) -> usize {
        self.envs * self.steps
    }

    /// Samples per minibatch: `batch_size / minibatches` (exact once [`PpoSpec::check`] passed).
    pub fn minibatch_size(&self) -> usize {
        self.batch_size() / self.minibatches.max(1)
    }
}

// ---------------------------------------------------------------------------------------------
// GAE and explained variance (plain slices)
// ---------------------------------------------------------------------------------------------

fn check_len(context: &'static str, len: usize, expected: usize, what: &str) -> Result<()> {
    if len == expected {
        Ok(())
    } else {
        Err(Error::Shape { context, expected: format!("[{expected}] ({what})"), got: vec![len] })
    }
}

/// Generalised advantage estimation (Eq. 2.13) in CleanRL's formulation, on time-major buffers
/// `[steps][envs]` flattened to index `t·envs + e`.
///
/// `dones[t]` is the done flag of the observation of step t; `next_value` and `next_done` (one per
/// environment) belong to the observation after the last step. With d the done flags,
/// δ_t = r_t + γ·V_{t+1}·(1 − d_{t+1}) − V_t and A_t = δ_t + γλ·(1 − d_{t+1})·A_{t+1}.
/// Returns `(advantages, returns)` with returns = advantages + values.
#[allow(clippy::too_many_arguments)]
pub fn gae(
    rewards: &[f32],
    values: &[f32],
    dones: &[f32],
    next_value: &[f32],
    next_done: &[f32],
    envs: usize,
    gamma: f32,
    lambda: f32,
) -> Result<(Vec<f32>, Vec<f32>)> {
    if envs == 0 {
        return Err(Error::Invalid("gae: envs must be at least 1".into()));
    }
    let n = rewards.len();
    if !n.is_multiple_of(envs) {
        return Err(Error::Shape {
            context: "ppo::gae rewards",
            expected: format!("[steps · envs] with envs = {envs}"),
            got: vec![n],
        });
    }
    check_len("ppo::gae values", values.len(), n, "as many as rewards")?;
    check_len("ppo::gae dones", dones.len(), n, "as many as rewards")?;
    check_len("ppo::gae next_value", next_value.len(), envs, "one per environment")?;
    check_len("ppo::gae next_done", next_done.len(), envs, "one per environment")?;
    let steps = n / envs;
    let mut advantages = vec![0.0f32; n];
    for e in 0..envs {
        let mut lastgaelam = 0.0f32;
        for t in (0..steps).rev() {
            let i = t * envs + e;
            let (nextnonterminal, nextvalues) = if t + 1 == steps {
                (1.0 - next_done[e], next_value[e])
            } else {
                (1.0 - dones[i + envs], values[i + envs])
            };
            let delta = rewards[i] + gamma * nextvalues * nextnonterminal - values[i];
            lastgaelam = delta + gamma * lambda * nextnonterminal * lastgaelam;
            advantages[i] = lastgaelam;
        }
    }
    let returns = advantages.iter().zip(values).map(|(a, v)| a + v).collect();
    Ok((advantages, returns))
}

/// Explained variance 1 − Var[R − V] / Var[R] (population variances, as numpy's `var`); NaN when
/// Var[R] = 0, as in CleanRL. Errors when the lengths differ.
pub fn explained_variance(values: &[f32], returns: &[f32]) -> Result<f64> {
    check_len("ppo::explained_variance values", values.len(), returns.len(), "as many as returns")?;
    let var = |xs: &mut dyn Iterator<Item = f64>| {
        let xs: Vec<f64> = xs.collect();
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n
    };
    let var_y = var(&mut returns.iter().map(|&r| r as f64));
    if var_y == 0.0 || returns.is_empty() {
        return Ok(f64::NAN);
    }
    let var_res = var(&mut returns.iter().zip(values).map(|(&r, &v)| r as f64 - v as f64));
    Ok(1.0 - var_res / var_y)
}

// ---------------------------------------------------------------------------------------------
// Loss terms (candle tensors)
// ---------------------------------------------------------------------------------------------

/// Floor inside the logarithms of the entropies: 0·ln 0 evaluates to 0 with a finite gradient.
const ENTROPY_FLOOR: f64 = 1e-30;
/// Floor of the probability in [`log_prob`].
const LOGP_FLOOR: f64 = 1e-8;

fn scalar_f64(t: &Tensor) -> Result<f64> {
    Ok(t.to_dtype(DType::F64)?.to_scalar::<f64>()?)
}

fn same_1d(context: &'static str, t: &Tensor, n: usize) -> Result<()> {
    check_shape(context, t, &[Some(n)])
}

/// Per-minibatch advantage normalisation (a − mean) / (unbiased std + 1e-8); `adv` is [B], B ≥ 2.
pub fn normalize_advantages(adv: &Tensor) -> Result<Tensor> {
    check_shape("ppo::normalize_advantages", adv, &[None])?;
    let n = adv.dim(0)?;
    if n < 2 {
        return Err(Error::Invalid(format!(
            "normalize_advantages: the unbiased std needs at least 2 samples, got {n}"
        )));
    }
    let centered = adv.broadcast_sub(&adv.mean_all()?)?; // [B]
    let std = (centered.sqr()?.sum_all()? / (n as f64 - 1.0))?.sqrt()?; // []
    Ok(centered.broadcast_div(&(std + 1e-8)?)?)
}

/// The clipped surrogate loss of one minibatch and its logged statistics.
#[derive(Debug, Clone)]
pub struct PolicyLoss {
    /// mean(max(pg_loss1, pg_loss2)), the negated clipped objective of Eq. 2.18 (carries gradient).
    pub loss: Tensor,
    /// CleanRL's approx_kl = mean((ratio − 1) − logratio), without gradient.
    pub approx_kl: f64,
    /// Fraction of samples with |ratio − 1| > clip, without gradient.
    pub clipfrac: f64,
}

/// The clipped policy loss (Eq. 2.18, CleanRL): `new_logp`, `old_logp` and `adv` are [B];
/// ratio = exp(new_logp − old_logp), pg_loss1 = −adv·ratio,
/// pg_loss2 = −adv·clamp(ratio, 1 − clip, 1 + clip), loss = mean(max(pg_loss1, pg_loss2)).
pub fn policy_loss(new_logp: &Tensor, old_logp: &Tensor, adv: &Tensor, clip: f64) -> Result<PolicyLoss> {
    check_shape("ppo::policy_loss new_logp", new_logp, &[None])?;
    let n = new_logp.dim(0)?;
    same_1d("ppo::policy_loss old_logp", old_logp, n)?;
    same_1d("ppo::policy_loss adv", adv, n)?;
    let logratio = (new_logp - old_logp)?; // [B]
    let ratio = logratio.exp()?; // [B]
    let pg_loss1 = (adv.neg()? * &ratio)?;
    let pg_loss2 = (adv.neg()? * ratio.clamp(1.0 - clip, 1.0 + clip)?)?;
    let loss = pg_loss1.maximum(&pg_loss2)?.mean_all()?;
    let (logratio, ratio) = (logratio.detach(), ratio.detach());
    let approx_kl = scalar_f64(&((&ratio - 1.0)? - &logratio)?.mean_all()?)?;
    let clipfrac = scalar_f64(&(&ratio - 1.0)?.abs()?.gt(clip)?.to_dtype(DType::F64)?.mean_all()?)?;
    Ok(PolicyLoss { loss, approx_kl, clipfrac })
}

/// CleanRL's value loss on [B] tensors: with `clip_vloss`,
/// 0.5·mean(max((v − R)², (old + clamp(v − old, −clip, clip) − R)²)), otherwise 0.5·mean((v − R)²).
pub fn value_loss(new_v: &Tensor, old_v: &Tensor, returns: &Tensor, clip: f64, clip_vloss: bool) -> Result<Tensor> {
    check_shape("ppo::value_loss new_v", new_v, &[None])?;
    let n = new_v.dim(0)?;
    same_1d("ppo::value_loss old_v", old_v, n)?;
    same_1d("ppo::value_loss returns", returns, n)?;
    let v_loss_unclipped = (new_v - returns)?.sqr()?; // [B]
    let v_loss = if clip_vloss {
        let v_clipped = (old_v + (new_v - old_v)?.clamp(-clip, clip)?)?;
        let v_loss_clipped = (v_clipped - returns)?.sqr()?;
        v_loss_unclipped.maximum(&v_loss_clipped)?.mean_all()?
    } else {
        v_loss_unclipped.mean_all()?
    };
    Ok((v_loss * 0.5)?)
}

/// −p·ln p elementwise, 0 at p = 0 with a finite gradient.
fn neg_p_ln_p(p: &Tensor) -> Result<Tensor> {
    Ok((p * p.maximum(ENTROPY_FLOOR)?.log()?)?.neg()?)
}

/// Per-sample entropy −Σ_a p_a ln p_a of categorical distributions `probs` [B, A] (rows assumed
/// normalised), returned as [B]; safe at p = 0.
pub fn categorical_entropy(probs: &Tensor) -> Result<Tensor> {
    check_shape("ppo::categorical_entropy probs", probs, &[None, None])?;
    Ok(neg_p_ln_p(probs)?.sum(1)?)
}

/// ln p[b, a_b] for `probs` [B, A] and `actions` u32 [B], with the probability floored at 1e-8;
/// returns [B] with gradient towards `probs`. Errors on an action outside 0..A.
pub fn log_prob(probs: &Tensor, actions: &Tensor) -> Result<Tensor> {
    check_shape("ppo::log_prob probs", probs, &[None, None])?;
    let (b, a) = probs.dims2()?;
    same_1d("ppo::log_prob actions", actions, b)?;
    if actions.dtype() != DType::U32 {
        return Err(Error::Invalid(format!("log_prob: actions must be u32, got {:?}", actions.dtype())));
    }
    if b > 0 {
        let max = actions.max(0)?.to_scalar::<u32>()?;
        if max as usize >= a {
            return Err(Error::Invalid(format!("log_prob: action {max} out of range for {a} actions")));
        }
    }
    let picked = probs.gather(&actions.unsqueeze(1)?, 1)?.squeeze(1)?; // [B]
    Ok(picked.maximum(LOGP_FLOOR)?.log()?)
}

/// Per-element blending entropy −β ln β − (1 − β) ln(1 − β) of the blending weights β (Eq. 4.3),
/// any shape; safe at β = 0 and β = 1.
pub fn blend_entropy(beta: &Tensor) -> Result<Tensor> {
    let one_minus = beta.affine(-1.0, 1.0)?;
    Ok((neg_p_ln_p(beta)? + neg_p_ln_p(&one_minus)?)?)
}

/// CleanRL's linear annealing: lr·(1 − (update − 1)/updates) for `update` counted from 1 to
/// `updates` (update 0 is treated as 1; with `updates` = 0 the rate is returned unchanged).
pub fn anneal(lr: f64, update: usize, updates: usize) -> f64 {
    if updates == 0 {
        return lr;
    }
    let frac = 1.0 - update.saturating_sub(1) as f64 / updates as f64;
    frac * lr
}

// ---------------------------------------------------------------------------------------------
// Gradient clipping
// ---------------------------------------------------------------------------------------------

/// Clips the gradients of `vars` in place to a global L2 norm of `max_norm`, as PyTorch's
/// `clip_grad_norm_`: with coef = max_norm / (norm + 1e-6), every gradient is multiplied by coef
/// when coef < 1. Variables without a gradient are ignored (and a variable listed twice counts
/// once). Returns the norm before clipping, for logging.
pub fn clip_grad_norm(grads: &mut GradStore, vars: &[Var], max_norm: f64) -> Result<f64> {
    if !(max_norm.is_finite() && max_norm > 0.0) {
        return Err(Error::Invalid(format!("clip_grad_norm: max_norm must be positive, got {max_norm}")));
    }
    let mut seen = HashSet::new();
    let mut present: Vec<&Var> = Vec::new();
    let mut sum_sq = 0.0f64;
    for var in vars {
        if !seen.insert(var.as_tensor().id()) {
            continue;
        }
        if let Some(g) = grads.get(var.as_tensor()) {
            sum_sq += scalar_f64(&g.sqr()?.sum_all()?)?;
            present.push(var);
        }
    }
    let norm = sum_sq.sqrt();
    if !norm.is_finite() {
        tracing::warn!(norm, "clip_grad_norm: the gradient norm is not finite");
    }
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        for var in present {
            if let Some(g) = grads.get(var.as_tensor()) {
                let scaled = (g * coef)?;
                grads.insert(var.as_tensor(), scaled);
            }
        }
    }
    Ok(norm)
}

// ---------------------------------------------------------------------------------------------
// Adam with checkpointable state
// ---------------------------------------------------------------------------------------------

const BETA1: f64 = 0.9;
const BETA2: f64 = 0.999;
/// Name of the optimiser's global step count in [`Adam::state`].
const STEP_KEY: &str = "step";

#[derive(Debug)]
struct Slot {
    var: Var,
    /// First moment.
    m: Var,
    /// Second moment.
    v: Var,
    /// Updates this parameter received (torch keeps the step per parameter: a parameter skipped
    /// for lack of a gradient does not advance its bias correction).
    step: u64,
}

#[derive(Debug)]
struct Group {
    name: String,
    slots: Vec<Slot>,
}

/// Adam exactly as `torch.optim.Adam` (β = 0.9, 0.999, no weight decay, not amsgrad), over named
/// parameter groups, with state that can be exported to and restored from a [`VarMap`].
///
/// Per parameter with a gradient g at its t-th update: m ← m + (g − m)(1 − β1),
/// v ← β2·v + (1 − β2)·g², p ← p − lr/(1 − β1^t) · m / (√v / √(1 − β2^t) + ε).
/// Freezing a group means not handing it to the optimiser.
#[derive(Debug)]
pub struct Adam {
    groups: Vec<Group>,
    lr: f64,
    eps: f64,
    steps: u64,
}

fn lock(map: &VarMap) -> Result<std::sync::MutexGuard<'_, std::collections::HashMap<String, Var>>> {
    map.data().lock().map_err(|_| Error::Invalid("optimizer state: the VarMap's lock is poisoned".into()))
}

fn check_rate(what: &str, x: f64) -> Result<()> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(Error::Invalid(format!("Adam: {what} must be a non-negative number, got {x}")))
    }
}

impl Adam {
    /// An optimiser over `groups` (name, parameters) with learning rate `lr` and ε `eps`. Group
    /// names must be distinct, non-empty, without `/` and not `step`; parameters must be floats
    /// and appear once.
    pub fn new(groups: Vec<(String, Vec<Var>)>, lr: f64, eps: f64) -> Result<Adam> {
        check_rate("lr", lr)?;
        check_rate("eps", eps)?;
        let mut names = BTreeSet::new();
        let mut ids = HashSet::new();
        let mut out = Vec::with_capacity(groups.len());
        for (name, vars) in groups {
            if name.is_empty() || name.contains('/') || name == STEP_KEY {
                return Err(Error::Invalid(format!(
                    "Adam: group name `{name}` must be non-empty, contain no `/` and not be `{STEP_KEY}`"
                )));
            }
            if !names.insert(name.clone()) {
                return Err(Error::Invalid(format!("Adam: group `{name}` given twice")));
            }
            let mut slots = Vec::with_capacity(vars.len());
            for (i, var) in vars.into_iter().enumerate() {
                if !var.dtype().is_float() {
                    return Err(Error::Invalid(format!(
                        "Adam: parameter {name}/{i} has dtype {:?}, expected a float",
                        var.dtype()
                    )));
                }
                if !ids.insert(var.as_tensor().id()) {
                    return Err(Error::Invalid(format!("Adam: parameter {name}/{i} appears twice")));
                }
                let m = Var::zeros(var.shape(), var.dtype(), var.device())?;
                let v = Var::zeros(var.shape(), var.dtype(), var.device())?;
                slots.push(Slot { var, m, v, step: 0 });
            }
            out.push(Group { name, slots });
        }
        Ok(Adam { groups: out, lr, eps, steps: 0 })
    }

    /// Sets the learning rate of every group (annealing).
    pub fn set_lr(&mut self, lr: f64) {
        self.lr = lr;
    }

    /// The learning rate.
    pub fn lr(&self) -> f64 {
        self.lr
    }

    /// Number of [`Adam::step`] calls so far.
    pub fn step_count(&self) -> u64 {
        self.steps
    }

    /// The group names, in the order given.
    pub fn group_names(&self) -> Vec<&str> {
        self.groups.iter().map(|g| g.name.as_str()).collect()
    }

    /// One update of every parameter that has a gradient in `grads`; parameters without one are
    /// skipped, as in torch. Gradient shapes are checked before any parameter changes.
    pub fn step(&mut self, grads: &GradStore) -> Result<()> {
        for g in &self.groups {
            for (i, s) in g.slots.iter().enumerate() {
                if let Some(grad) = grads.get(s.var.as_tensor()) {
                    if grad.shape() != s.var.shape() {
                        return Err(Error::Invalid(format!(
                            "Adam: gradient of {}/{i} has shape {:?}, the parameter {:?}",
                            g.name,
                            grad.dims(),
                            s.var.dims()
                        )));
                    }
                }
            }
        }
        self.steps += 1;
        for g in &mut self.groups {
            for s in &mut g.slots {
                let Some(grad) = grads.get(s.var.as_tensor()) else { continue };
                let grad = grad.detach().to_dtype(s.var.dtype())?;
                s.step += 1;
                let t = s.step as f64;
                let m_old = s.m.as_tensor().detach();
                let v_old = s.v.as_tensor().detach();
                // exp_avg.lerp_(grad, 1 − β1); exp_avg_sq.mul_(β2).addcmul_(grad, grad, 1 − β2)
                let m = (&m_old + ((&grad - &m_old)? * (1.0 - BETA1))?)?;
                let v = ((&v_old * BETA2)? + (grad.sqr()? * (1.0 - BETA2))?)?;
                let bias_correction1 = 1.0 - BETA1.powf(t);
                let bias_correction2 = 1.0 - BETA2.powf(t);
                let step_size = self.lr / bias_correction1;
                let denom = ((v.sqrt()? / bias_correction2.sqrt())? + self.eps)?;
                let p = (s.var.as_tensor().detach() - (m.div(&denom)? * step_size)?)?;
                s.m.set(&m)?;
                s.v.set(&v)?;
                s.var.set(&p)?;
            }
        }
        Ok(())
    }

    /// The optimiser's state as a [`VarMap`] of copies: `GROUP/INDEX/m`, `GROUP/INDEX/v` (the
    /// moments, shaped and typed as the parameter), `GROUP/INDEX/step` (that parameter's update
    /// count, an f64 scalar) and `step` (the number of [`Adam::step`] calls, an f64 scalar).
    /// A fresh optimiser's state is the template into which a saved state can be loaded.
    pub fn state(&self) -> Result<VarMap> {
        let map = VarMap::new();
        {
            let mut data = lock(&map)?;
            let device = self
                .groups
                .iter()
                .flat_map(|g| g.slots.first())
                .map(|s| s.var.device().clone())
                .next()
                .unwrap_or(Device::Cpu);
            data.insert(STEP_KEY.to_string(), Var::from_tensor(&Tensor::new(self.steps as f64, &device)?)?);
            for g in &self.groups {
                for (i, s) in g.slots.iter().enumerate() {
                    let prefix = format!("{}/{i}", g.name);
                    data.insert(format!("{prefix}/m"), Var::from_tensor(&s.m.as_tensor().detach())?);
                    data.insert(format!("{prefix}/v"), Var::from_tensor(&s.v.as_tensor().detach())?);
                    let step = Tensor::new(s.step as f64, s.var.device())?;
                    data.insert(format!("{prefix}/step"), Var::from_tensor(&step)?);
                }
            }
        }
        Ok(map)
    }

    /// Restores a state written by [`Adam::state`] for the same groups and parameter shapes.
    /// Every entry is checked (names, shapes, step counts) before anything changes; an error
    /// names the entry at fault.
    pub fn load_state(&mut self, map: &VarMap) -> Result<()> {
        let data = lock(map)?;
        let err = |name: &str, msg: String| Error::Invalid(format!("optimizer state: entry `{name}`: {msg}"));
        let get = |name: &str| data.get(name).ok_or_else(|| err(name, "missing".into()));
        let read_step = |name: &str| -> Result<u64> {
            let t = get(name)?;
            if !t.dims().is_empty() {
                return Err(err(name, format!("expected a scalar, got shape {:?}", t.dims())));
            }
            let x = scalar_f64(t.as_tensor())?;
            if !(x.is_finite() && x >= 0.0 && x.fract() == 0.0 && x <= (1u64 << 53) as f64) {
                return Err(err(name, format!("expected a non-negative whole number, got {x}")));
            }
            Ok(x as u64)
        };
        let mut expected: BTreeSet<String> = BTreeSet::from([STEP_KEY.to_string()]);
        let steps = read_step(STEP_KEY)?;
        let mut new_state: BTreeMap<(usize, usize), (Tensor, Tensor, u64)> = BTreeMap::new();
        for (gi, g) in self.groups.iter().enumerate() {
            for (i, s) in g.slots.iter().enumerate() {
                let prefix = format!("{}/{i}", g.name);
                let mut moment = |kind: &str| -> Result<Tensor> {
                    let name = format!("{prefix}/{kind}");
                    let t = get(&name)?;
                    if t.shape() != s.var.shape() {
                        return Err(err(
                            &name,
                            format!("expected shape {:?} (the parameter's), got {:?}", s.var.dims(), t.dims()),
                        ));
                    }
                    expected.insert(name);
                    Ok(t.as_tensor().detach().to_dtype(s.var.dtype())?.to_device(s.var.device())?)
                };
                let m = moment("m")?;
                let v = moment("v")?;
                let step_name = format!("{prefix}/step");
                let step = read_step(&step_name)?;
                if step > steps {
                    return Err(err(&step_name, format!("{step} updates exceed the optimizer's {steps} steps")));
                }
                expected.insert(step_name);
                new_state.insert((gi, i), (m, v, step));
            }
        }
        let unknown: Vec<&String> = data.keys().filter(|k| !expected.contains(*k)).collect();
        if let Some(first) = unknown.first() {
            return Err(err(
                first,
                format!("not a parameter of this optimizer (groups: {})", self.group_names().join(", ")),
            ));
        }
        for ((gi, i), (m, v, step)) in new_state {
            let s = &mut self.groups[gi].slots[i];
            s.m.set(&m)?;
            s.v.set(&v)?;
            s.step = step;
        }
        self.steps = steps;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    fn uniform(rng: &mut SplitMix64, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| lo + (hi - lo) * rng.next_f64()).collect()
    }

    fn t64(xs: &[f64]) -> Tensor {
        Tensor::from_slice(xs, xs.len(), &Device::Cpu).expect("tensor")
    }

    fn t32(xs: &[f64]) -> Tensor {
        t64(xs).to_dtype(DType::F32).expect("f32")
    }

    fn vec1(t: &Tensor) -> Vec<f64> {
        t.to_dtype(DType::F64).and_then(|t| t.to_vec1::<f64>()).expect("vec1")
    }

    fn scalar(t: &Tensor) -> f64 {
        scalar_f64(t).expect("scalar")
    }

    fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
        assert!((a - b).abs() <= tol * (1.0 + b.abs()), "{what}: {a} vs {b}");
    }

    // ----- GAE -----------------------------------------------------------------------------

    /// Naive GAE: A_t = Σ_l (γλ)^l δ_{t+l}, the sum stopping once an episode ends, with every δ
    /// computed on its own (no recursion).
    #[allow(clippy::too_many_arguments)]
    fn naive_gae(r: &[f32], v: &[f32], d: &[f32], nv: &[f32], nd: &[f32], envs: usize, g: f64, l: f64) -> Vec<f64> {
        let steps = r.len() / envs;
        // Value and done flag of the observation that follows step t in env e.
        let next = |t: usize, e: usize| -> (f64, f64) {
            if t + 1 < steps {
                (v[(t + 1) * envs + e] as f64, d[(t + 1) * envs + e] as f64)
            } else {
                (nv[e] as f64, nd[e] as f64)
            }
        };
        let delta = |t: usize, e: usize| {
            let (vn, dn) = next(t, e);
            r[t * envs + e] as f64 + g * vn * (1.0 - dn) - v[t * envs + e] as f64
        };
        let mut out = vec![0.0; r.len()];
        for e in 0..envs {
            for t in 0..steps {
                let mut sum = 0.0;
                for k in t..steps {
                    sum += (g * l).powi((k - t) as i32) * delta(k, e);
                    if next(k, e).1 == 1.0 {
                        break; // the episode ended after step k
                    }
                }
                out[t * envs + e] = sum;
            }
        }
        out
    }

    #[test]
    fn gae_matches_naive_sum_of_td_residuals() {
        let mut rng = SplitMix64::new(7);
        let (envs, steps) = (5, 23);
        let n = envs * steps;
        let f = |xs: Vec<f64>| xs.into_iter().map(|x| x as f32).collect::<Vec<f32>>();
        let rewards = f(uniform(&mut rng, n, -1.0, 2.0));
        let values = f(uniform(&mut rng, n, -3.0, 3.0));
        let dones: Vec<f32> = (0..n).map(|_| if rng.next_f64() < 0.15 { 1.0 } else { 0.0 }).collect();
        let next_value = f(uniform(&mut rng, envs, -3.0, 3.0));
        let next_done = vec![0.0, 1.0, 0.0, 1.0, 0.0];
        assert!(dones.iter().filter(|&&x| x == 1.0).count() > 5, "want several episode ends");
        let (adv, ret) = gae(&rewards, &values, &dones, &next_value, &next_done, envs, 0.99, 0.95).expect("gae");
        let expected = naive_gae(&rewards, &values, &dones, &next_value, &next_done, envs, 0.99, 0.95);
        for i in 0..n {
            assert_close(adv[i] as f64, expected[i], 1e-5, &format!("advantage {i}"));
            assert_close(ret[i] as f64, expected[i] + values[i] as f64, 1e-5, &format!("return {i}"));
        }
    }

    #[test]
    fn gae_hand_computed_three_steps() {
        // One env, γ = λ = 0.5 (γλ = 0.25), rewards [1, 2, 3], values [0.5, 1, 1.5],
        // dones [0, 0, 1] (the observation of step 2 starts a new episode), next value 2, next done 0.
        // t = 2: δ = 3 + 0.5·2 − 1.5 = 2.5;            A = 2.5
        // t = 1: δ = 2 + 0 (done at t + 1) − 1 = 1;     A = 1
        // t = 0: δ = 1 + 0.5·1 − 0.5 = 1;               A = 1 + 0.25·1 = 1.25
        // returns = A + V = [1.75, 2, 4].
        let (adv, ret) =
            gae(&[1.0, 2.0, 3.0], &[0.5, 1.0, 1.5], &[0.0, 0.0, 1.0], &[2.0], &[0.0], 1, 0.5, 0.5).expect("gae");
        assert_eq!(adv, vec![1.25, 1.0, 2.5]);
        assert_eq!(ret, vec![1.75, 2.0, 4.0]);
    }

    #[test]
    fn gae_rejects_bad_shapes() {
        let z = [0.0f32; 6];
        assert!(gae(&z, &z, &z, &[0.0; 2], &[0.0; 2], 2, 0.9, 0.9).is_ok());
        assert!(gae(&z, &z[..5], &z, &[0.0; 2], &[0.0; 2], 2, 0.9, 0.9).is_err());
        assert!(gae(&z, &z, &z[..4], &[0.0; 2], &[0.0; 2], 2, 0.9, 0.9).is_err());
        assert!(gae(&z, &z, &z, &[0.0; 3], &[0.0; 2], 2, 0.9, 0.9).is_err());
        assert!(gae(&z, &z, &z, &[0.0; 2], &[0.0; 1], 2, 0.9, 0.9).is_err());
        assert!(gae(&z[..5], &z[..5], &z[..5], &[0.0; 2], &[0.0; 2], 2, 0.9, 0.9).is_err());
        assert!(gae(&z, &z, &z, &[], &[], 0, 0.9, 0.9).is_err());
    }

    #[test]
    fn explained_variance_matches_definition() {
        // R = [1, 2, 3, 4] (Var 1.25), V = [1, 2, 2, 5], R − V = [0, 0, 1, −1] (Var 0.5): 1 − 0.4.
        let ev = explained_variance(&[1.0, 2.0, 2.0, 5.0], &[1.0, 2.0, 3.0, 4.0]).expect("ev");
        assert_close(ev, 0.6, 1e-12, "explained variance");
        assert!(explained_variance(&[1.0, 2.0], &[3.0, 3.0]).expect("ev").is_nan());
        assert_eq!(explained_variance(&[1.0, 2.0], &[1.0, 2.0]).expect("ev"), 1.0);
        assert!(explained_variance(&[1.0], &[1.0, 2.0]).is_err());
    }

    // ----- losses ----------------------------------------------------------------------------

    #[test]
    fn normalize_advantages_matches_naive() {
        let mut rng = SplitMix64::new(1);
        let a = uniform(&mut rng, 17, -4.0, 9.0);
        let n = a.len() as f64;
        let mean = a.iter().sum::<f64>() / n;
        let std = (a.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let got = vec1(&normalize_advantages(&t32(&a)).expect("norm"));
        for (g, x) in got.iter().zip(&a) {
            assert_close(*g, (x - mean) / (std + 1e-8), 1e-5, "normalised advantage");
        }
        assert!(normalize_advantages(&t32(&[1.0])).is_err());
    }

    /// Random log-probabilities whose ratios fall on both sides of the clipping range, and
    /// advantages of both signs.
    fn policy_inputs(rng: &mut SplitMix64, n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let old = uniform(rng, n, -3.0, -0.1);
        let new = old.iter().map(|o| o + 0.6 * (rng.next_f64() - 0.5)).collect();
        let adv = uniform(rng, n, -2.0, 2.0);
        (new, old, adv)
    }

    fn naive_policy(new: &[f64], old: &[f64], adv: &[f64], clip: f64) -> (f64, f64, f64) {
        let n = new.len() as f64;
        let (mut loss, mut kl, mut frac) = (0.0, 0.0, 0.0);
        for i in 0..new.len() {
            let lr = new[i] - old[i];
            let ratio = lr.exp();
            let clipped = ratio.max(1.0 - clip).min(1.0 + clip);
            loss += (-adv[i] * ratio).max(-adv[i] * clipped) / n;
            kl += ((ratio - 1.0) - lr) / n;
            if (ratio - 1.0).abs() > clip {
                frac += 1.0 / n;
            }
        }
        (loss, kl, frac)
    }

    #[test]
    fn policy_loss_matches_naive() {
        let mut rng = SplitMix64::new(2);
        let (new, old, adv) = policy_inputs(&mut rng, 64);
        let got = policy_loss(&t32(&new), &t32(&old), &t32(&adv), 0.1).expect("policy loss");
        let (loss, kl, frac) = naive_policy(&new, &old, &adv, 0.1);
        assert!(frac > 0.2 && frac < 0.8, "both regimes should occur, clipfrac {frac}");
        assert_close(scalar(&got.loss), loss, 1e-5, "loss");
        assert_close(got.approx_kl, kl, 1e-5, "approx_kl");
        assert_close(got.clipfrac, frac, 1e-9, "clipfrac");
        assert!(policy_loss(&t32(&new), &t32(&old[..3]), &t32(&adv), 0.1).is_err());
    }

    /// Central finite differences of a scalar function of one vector.
    fn finite_diff(f: impl Fn(&[f64]) -> f64, x: &[f64], h: f64) -> Vec<f64> {
        (0..x.len())
            .map(|i| {
                let (mut up, mut down) = (x.to_vec(), x.to_vec());
                up[i] += h;
                down[i] -= h;
                (f(&up) - f(&down)) / (2.0 * h)
            })
            .collect()
    }

    fn grad_of(f: impl Fn(&Tensor) -> Tensor, x: &[f64]) -> Vec<f64> {
        let var = Var::from_slice(x, x.len(), &Device::Cpu).expect("var");
        let grads = f(var.as_tensor()).backward().expect("backward");
        vec1(grads.get(var.as_tensor()).expect("gradient"))
    }

    #[test]
    fn policy_loss_gradient_matches_finite_differences() {
        let mut rng = SplitMix64::new(3);
        let clip = 0.1;
        let (mut new, old, adv) = policy_inputs(&mut rng, 48);
        // Keep away from the kinks of the clipping at ratio = 1 ± clip.
        for (x, o) in new.iter_mut().zip(&old) {
            let r = (*x - o).exp();
            if (r - 1.0 - clip).abs() < 1e-3 || (r - 1.0 + clip).abs() < 1e-3 {
                *x += 0.01;
            }
        }
        let (old_t, adv_t) = (t64(&old), t64(&adv));
        let analytic = grad_of(|x| policy_loss(x, &old_t, &adv_t, clip).expect("loss").loss, &new);
        let numeric = finite_diff(|x| naive_policy(x, &old, &adv, clip).0, &new, 1e-6);
        assert!(analytic.iter().filter(|g| **g == 0.0).count() > 3, "some samples should be clipped");
        assert!(analytic.iter().filter(|g| **g != 0.0).count() > 3, "some samples should pass");
        for (i, (a, b)) in analytic.iter().zip(&numeric).enumerate() {
            assert_close(*a, *b, 1e-6, &format!("d loss / d new_logp[{i}]"));
        }
    }

    fn naive_value(new: &[f64], old: &[f64], ret: &[f64], clip: f64, clip_vloss: bool) -> f64 {
        let n = new.len() as f64;
        let mut sum = 0.0;
        for i in 0..new.len() {
            let unclipped = (new[i] - ret[i]).powi(2);
            sum += if clip_vloss {
                let d = (new[i] - old[i]).max(-clip).min(clip);
                unclipped.max((old[i] + d - ret[i]).powi(2))
            } else {
                unclipped
            };
        }
        0.5 * sum / n
    }

    #[test]
    fn value_loss_matches_naive_in_both_modes() {
        let mut rng = SplitMix64::new(4);
        let old = uniform(&mut rng, 50, -2.0, 2.0);
        let new: Vec<f64> = old.iter().map(|o| o + 0.5 * (rng.next_f64() - 0.5)).collect();
        let ret = uniform(&mut rng, 50, -2.0, 2.0);
        let (clipped, plain) = (naive_value(&new, &old, &ret, 0.1, true), naive_value(&new, &old, &ret, 0.1, false));
        assert!(clipped > plain + 1e-3, "clipping should matter on this data");
        for (mode, expected) in [(true, clipped), (false, plain)] {
            let got = value_loss(&t32(&new), &t32(&old), &t32(&ret), 0.1, mode).expect("value loss");
            assert_close(scalar(&got), expected, 1e-5, &format!("value loss, clip_vloss = {mode}"));
        }
        // Gradient of the clipped loss.
        let (old_t, ret_t) = (t64(&old), t64(&ret));
        let analytic = grad_of(|x| value_loss(x, &old_t, &ret_t, 0.1, true).expect("loss"), &new);
        let numeric = finite_diff(|x| naive_value(x, &old, &ret, 0.1, true), &new, 1e-7);
        for (i, (a, b)) in analytic.iter().zip(&numeric).enumerate() {
            assert_close(*a, *b, 1e-5, &format!("d v_loss / d v[{i}]"));
        }
    }

    #[test]
    fn categorical_entropy_matches_naive_and_is_safe_at_zero() {
        let mut rng = SplitMix64::new(5);
        let (b, a) = (6, 18);
        let mut rows: Vec<Vec<f64>> = (0..b).map(|_| uniform(&mut rng, a, 0.0, 1.0)).collect();
        rows[2][3] = 0.0;
        rows[4] = vec![0.0; a];
        rows[4][7] = 1.0; // a one-hot row: entropy 0
        for row in &mut rows {
            let s: f64 = row.iter().sum();
            row.iter_mut().for_each(|p| *p /= s);
        }
        let flat: Vec<f64> = rows.concat();
        let probs = Tensor::from_slice(&flat, (b, a), &Device::Cpu).expect("probs");
        let got = vec1(&categorical_entropy(&probs.to_dtype(DType::F32).expect("f32")).expect("entropy"));
        for (i, row) in rows.iter().enumerate() {
            let h: f64 = row.iter().filter(|p| **p > 0.0).map(|p| -p * p.ln()).sum();
            assert_close(got[i], h, 1e-5, &format!("entropy of row {i}"));
        }
        assert_eq!(got[4], 0.0);
        // Gradient −(ln p + 1) where p > 0, finite where p = 0.
        let var = Var::from_tensor(&probs).expect("var");
        let grads = categorical_entropy(var.as_tensor()).and_then(|h| Ok(h.sum_all()?)).expect("sum");
        let grads = grads.backward().expect("backward");
        let g = grads.get(var.as_tensor()).expect("grad").flatten_all().expect("flat");
        let g = vec1(&g);
        for (gi, p) in g.iter().zip(&flat) {
            assert!(gi.is_finite(), "gradient at p = {p} is {gi}");
            if *p > 0.0 {
                assert_close(*gi, -(p.ln() + 1.0), 1e-9, "d H / d p");
            }
        }
        assert!(categorical_entropy(&t32(&[0.5, 0.5])).is_err());
    }

    #[test]
    fn log_prob_matches_naive_and_passes_gradient() {
        let mut rng = SplitMix64::new(6);
        let (b, a) = (8, 5);
        let mut flat = uniform(&mut rng, b * a, 0.0, 1.0);
        flat[3 * a + 1] = 0.0; // picked below: floored at 1e-8
        let actions: Vec<u32> = (0..b as u32).map(|i| if i == 3 { 1 } else { (i * 7 + 2) % a as u32 }).collect();
        let acts = Tensor::from_slice(&actions, b, &Device::Cpu).expect("actions");
        let probs = Tensor::from_slice(&flat, (b, a), &Device::Cpu).expect("probs");
        let got = vec1(&log_prob(&probs.to_dtype(DType::F32).expect("f32"), &acts).expect("log prob"));
        for i in 0..b {
            let p = flat[i * a + actions[i] as usize];
            assert_close(got[i], p.max(1e-8).ln(), 1e-5, &format!("log prob {i}"));
        }
        let var = Var::from_tensor(&probs).expect("var");
        let grads = log_prob(var.as_tensor(), &acts).and_then(|l| Ok(l.sum_all()?)).expect("sum");
        let g = vec1(&grads.backward().expect("backward").get(var.as_tensor()).expect("grad").flatten_all().expect("flat"));
        for i in 0..b {
            for j in 0..a {
                let p = flat[i * a + j];
                let expected = if j == actions[i] as usize && i != 3 { 1.0 / p } else { 0.0 };
                assert_close(g[i * a + j], expected, 1e-9, &format!("d logp / d p[{i}, {j}]"));
            }
        }
        let bad = Tensor::from_slice(&[0u32, 5, 0, 0, 0, 0, 0, 0], b, &Device::Cpu).expect("bad");
        assert!(log_prob(&probs, &bad).is_err());
        assert!(log_prob(&probs, &acts.to_dtype(DType::I64).expect("i64")).is_err());
    }

    fn naive_blend(beta: &[f64]) -> f64 {
        beta.iter()
            .map(|&b| {
                let h = |p: f64| if p > 0.0 { -p * p.ln() } else { 0.0 };
                h(b) + h(1.0 - b)
            })
            .sum()
    }

    #[test]
    fn blend_entropy_matches_naive_with_gradient() {
        let mut rng = SplitMix64::new(8);
        let beta = uniform(&mut rng, 20, 0.01, 0.99);
        let got = vec1(&blend_entropy(&t32(&beta)).expect("blend entropy"));
        for (g, b) in got.iter().zip(&beta) {
            assert_close(*g, naive_blend(&[*b]), 1e-5, "blend entropy");
        }
        let analytic = grad_of(|x| blend_entropy(x).and_then(|h| Ok(h.sum_all()?)).expect("sum"), &beta);
        let numeric = finite_diff(naive_blend, &beta, 1e-6);
        for (i, (a, b)) in analytic.iter().zip(&numeric).enumerate() {
            assert_close(*a, *b, 1e-6, &format!("d H_B / d β[{i}]"));
        }
        // Safe at the ends: value 0, finite gradient.
        let ends = [0.0, 1.0];
        assert_eq!(vec1(&blend_entropy(&t32(&ends)).expect("ends")), vec![0.0, 0.0]);
        let g = grad_of(|x| blend_entropy(x).and_then(|h| Ok(h.sum_all()?)).expect("sum"), &ends);
        assert!(g.iter().all(|x| x.is_finite()), "gradient at 0 and 1: {g:?}");
    }

    #[test]
    fn anneal_is_cleanrl_linear_decay() {
        assert_eq!(anneal(1.0, 1, 4), 1.0);
        assert_eq!(anneal(1.0, 2, 4), 0.75);
        assert_eq!(anneal(2.0, 4, 4), 0.5);
        assert_eq!(anneal(2.0, 5, 4), 0.0);
    }

    // ----- gradient clipping -----------------------------------------------------------------

    /// Grads of loss = Σ w_i·x_i over vars x (gradient = w) plus one var outside the loss.
    fn linear_grads(ws: &[Vec<f64>]) -> (Vec<Var>, GradStore) {
        let vars: Vec<Var> = ws.iter().map(|w| Var::zeros(w.len(), DType::F32, &Device::Cpu).expect("var")).collect();
        let mut loss = Tensor::new(0f32, &Device::Cpu).expect("zero");
        for (v, w) in vars.iter().zip(ws) {
            loss = (loss + (v.as_tensor() * t32(w)).expect("mul").sum_all().expect("sum")).expect("add");
        }
        let grads = loss.backward().expect("backward");
        (vars, grads)
    }

    #[test]
    fn clip_grad_norm_scales_only_above_the_bound() {
        let ws = vec![vec![3.0, 0.0], vec![0.0, 4.0, 0.0]]; // global norm 5
        let outside = Var::zeros(2, DType::F32, &Device::Cpu).expect("var");

        let (mut vars, mut grads) = linear_grads(&ws);
        vars.push(outside.clone());
        vars.push(vars[0].clone()); // listed twice, counted once
        let norm = clip_grad_norm(&mut grads, &vars, 1.0).expect("clip");
        assert_close(norm, 5.0, 1e-7, "pre-clip norm");
        let coef = 1.0 / (5.0 + 1e-6);
        for (v, w) in vars.iter().zip(&ws) {
            let g = vec1(grads.get(v.as_tensor()).expect("grad"));
            for (gi, wi) in g.iter().zip(w) {
                assert_close(*gi, wi * coef, 1e-6, "clipped gradient");
            }
        }
        assert!(grads.get(outside.as_tensor()).is_none());

        let (vars, mut grads) = linear_grads(&ws);
        let norm = clip_grad_norm(&mut grads, &vars, 10.0).expect("clip");
        assert_close(norm, 5.0, 1e-7, "pre-clip norm");
        for (v, w) in vars.iter().zip(&ws) {
            assert_eq!(&vec1(grads.get(v.as_tensor()).expect("grad")), w, "untouched below the bound");
        }
        assert!(clip_grad_norm(&mut grads, &vars, 0.0).is_err());
    }

    // ----- Adam ------------------------------------------------------------------------------

    /// torch.optim.Adam's formula in f64 for one parameter vector (t = its own update count).
    struct NaiveAdam {
        m: Vec<f64>,
        v: Vec<f64>,
        t: i32,
    }

    impl NaiveAdam {
        fn step(&mut self, p: &mut [f64], g: &[f64], lr: f64, eps: f64) {
            self.t += 1;
            let (bc1, bc2) = (1.0 - 0.9f64.powi(self.t), 1.0 - 0.999f64.powi(self.t));
            for i in 0..p.len() {
                self.m[i] = 0.9 * self.m[i] + 0.1 * g[i];
                self.v[i] = 0.999 * self.v[i] + 0.001 * g[i] * g[i];
                let (m_hat, v_hat) = (self.m[i] / bc1, self.v[i] / bc2);
                p[i] -= lr * m_hat / (v_hat.sqrt() + eps);
            }
        }
    }

    const TARGET: [f64; 3] = [1.5, -2.0, 0.25];
    const WEIGHT: [f64; 3] = [1.0, 3.0, 0.5];

    /// Quadratic Σ w (x − c)² of `a` plus, when `with_b`, Σ (b − 1)² of `b`.
    fn quadratic(a: &Var, b: &Var, with_b: bool) -> GradStore {
        let dt = a.dtype();
        let c = t64(&TARGET).to_dtype(dt).expect("c");
        let w = t64(&WEIGHT).to_dtype(dt).expect("w");
        let mut loss = ((a.as_tensor() - c).expect("sub").sqr().expect("sqr") * w).expect("mul").sum_all().expect("sum");
        if with_b {
            let lb = (b.as_tensor() - 1.0).expect("sub").sqr().expect("sqr").sum_all().expect("sum");
            loss = (loss + lb).expect("add");
        }
        loss.backward().expect("backward")
    }

    fn adam_matches_naive(dtype: DType, tol: f64) {
        let a0 = [0.0, 0.5, -1.0];
        let b0 = [2.0, -3.0];
        let a = Var::from_tensor(&t64(&a0).to_dtype(dtype).expect("dt")).expect("a");
        let b = Var::from_tensor(&t64(&b0).to_dtype(dtype).expect("dt")).expect("b");
        let mut opt = Adam::new(vec![("net".into(), vec![a.clone()]), ("head".into(), vec![b.clone()])], 0.05, 1e-5)
            .expect("adam");
        let (mut pa, mut pb) = (a0.to_vec(), b0.to_vec());
        let mut na = NaiveAdam { m: vec![0.0; 3], v: vec![0.0; 3], t: 0 };
        let mut nb = NaiveAdam { m: vec![0.0; 2], v: vec![0.0; 2], t: 0 };
        for k in 0..25 {
            // b has no gradient for the first three steps: torch skips it and its bias correction
            // starts later.
            let with_b = k >= 3;
            let lr = anneal(0.05, k + 1, 25);
            opt.set_lr(lr);
            let grads = quadratic(&a, &b, with_b);
            opt.step(&grads).expect("step");
            let ga: Vec<f64> = (0..3).map(|i| 2.0 * WEIGHT[i] * (pa[i] - TARGET[i])).collect();
            na.step(&mut pa, &ga, lr, 1e-5);
            if with_b {
                let gb: Vec<f64> = pb.iter().map(|x| 2.0 * (x - 1.0)).collect();
                nb.step(&mut pb, &gb, lr, 1e-5);
            }
            for (got, want) in [(vec1(a.as_tensor()), &pa), (vec1(b.as_tensor()), &pb)] {
                for (x, y) in got.iter().zip(want.iter()) {
                    assert!((x - y).abs() < tol, "step {k}: {got:?} vs {want:?}");
                }
            }
        }
        assert_eq!(opt.step_count(), 25);
        assert!((pa[0] - a0[0]).abs() > 0.5, "the parameters should have moved");
    }

    #[test]
    fn adam_matches_naive_torch_formula() {
        adam_matches_naive(DType::F64, 1e-12);
        adam_matches_naive(DType::F32, 1e-6);
    }

    fn params(vars: &[&Var]) -> Vec<Vec<f64>> {
        vars.iter().map(|v| vec1(v.as_tensor())).collect()
    }

    #[test]
    fn adam_state_round_trip_continues_identically() {
        let new_pair = || {
            let a = Var::from_tensor(&t32(&[0.0, 0.5, -1.0])).expect("a");
            let b = Var::from_tensor(&t32(&[2.0, -3.0])).expect("b");
            (a, b)
        };
        let groups = |a: &Var, b: &Var| vec![("net".to_string(), vec![a.clone()]), ("head".to_string(), vec![b.clone()])];
        let (a1, b1) = new_pair();
        let mut opt1 = Adam::new(groups(&a1, &b1), 0.05, 1e-5).expect("adam");
        for k in 0..4 {
            opt1.step(&quadratic(&a1, &b1, k >= 2)).expect("step");
        }
        // Save through a safetensors file into the template of a fresh optimiser.
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("adam.safetensors");
        opt1.state().expect("state").save(&path).expect("save");

        let restore = |load: bool| {
            let a = Var::from_tensor(&a1.as_tensor().copy().expect("copy")).expect("a");
            let b = Var::from_tensor(&b1.as_tensor().copy().expect("copy")).expect("b");
            let mut opt = Adam::new(groups(&a, &b), 0.05, 1e-5).expect("adam");
            if load {
                let mut template = opt.state().expect("template");
                template.load(&path).expect("load file");
                opt.load_state(&template).expect("load state");
            }
            (a, b, opt)
        };
        let (a2, b2, mut opt2) = restore(true);
        let (a3, b3, mut opt3) = restore(false);
        assert_eq!(opt2.step_count(), 4);
        for _ in 0..6 {
            opt1.step(&quadratic(&a1, &b1, true)).expect("step");
            opt2.step(&quadratic(&a2, &b2, true)).expect("step");
            opt3.step(&quadratic(&a3, &b3, true)).expect("step");
        }
        assert_eq!(params(&[&a1, &b1]), params(&[&a2, &b2]), "restored optimiser diverged");
        assert_ne!(params(&[&a1, &b1]), params(&[&a3, &b3]), "without its state it should differ");
    }

    #[test]
    fn adam_load_state_names_the_bad_entry() {
        let a = Var::from_tensor(&t32(&[0.0, 0.5, -1.0])).expect("a");
        let mut opt = Adam::new(vec![("net".into(), vec![a.clone()])], 0.05, 1e-5).expect("adam");
        let message = |map: &VarMap, opt: &mut Adam| match opt.load_state(map) {
            Err(e) => e.to_string(),
            Ok(()) => panic!("load_state accepted a bad state"),
        };
        let state = opt.state().expect("state");
        lock(&state).expect("lock").insert("net/0/v".into(), Var::zeros(4, DType::F32, &Device::Cpu).expect("zeros"));
        let msg = message(&state, &mut opt);
        assert!(msg.contains("net/0/v") && msg.contains("shape"), "{msg}");

        let state = opt.state().expect("state");
        lock(&state).expect("lock").remove("net/0/m");
        assert!(message(&state, &mut opt).contains("net/0/m"));

        let state = opt.state().expect("state");
        lock(&state).expect("lock").insert("other/0/m".into(), Var::zeros(3, DType::F32, &Device::Cpu).expect("z"));
        assert!(message(&state, &mut opt).contains("other/0/m"));

        let state = opt.state().expect("state");
        lock(&state).expect("lock").insert("net/0/step".into(), Var::from_tensor(&Tensor::new(1.5f64, &Device::Cpu).expect("t")).expect("v"));
        assert!(message(&state, &mut opt).contains("net/0/step"));

        // A failed load leaves the optimiser as it was.
        assert_eq!(opt.step_count(), 0);
        assert!(opt.load_state(&opt.state().expect("state")).is_ok());
    }

    #[test]
    fn adam_rejects_bad_groups() {
        let a = Var::zeros(2, DType::F32, &Device::Cpu).expect("a");
        let b = Var::zeros(2, DType::F32, &Device::Cpu).expect("b");
        assert!(Adam::new(vec![("x".into(), vec![a.clone()]), ("x".into(), vec![b.clone()])], 1e-3, 1e-5).is_err());
        assert!(Adam::new(vec![("x".into(), vec![a.clone()]), ("y".into(), vec![a.clone()])], 1e-3, 1e-5).is_err());
        assert!(Adam::new(vec![("x/y".into(), vec![a.clone()])], 1e-3, 1e-5).is_err());
        assert!(Adam::new(vec![("x".into(), vec![a.clone()])], -1.0, 1e-5).is_err());
        let opt = Adam::new(vec![("x".into(), vec![a]), ("y".into(), vec![b])], 1e-3, 1e-5).expect("adam");
        assert_eq!(opt.group_names(), vec!["x", "y"]);
    }

    // ----- PpoSpec ---------------------------------------------------------------------------

    #[test]
    fn spec_defaults_and_sizes() {
        let spec = PpoSpec::default();
        spec.check("ppo.yaml").expect("defaults are valid");
        assert_eq!((spec.envs, spec.steps, spec.minibatches, spec.epochs), (32, 128, 4, 10));
        assert_eq!((spec.gamma, spec.gae_lambda, spec.clip), (0.99, 0.95, 0.1));
        assert_eq!((spec.ent_coef, spec.blend_ent_coef, spec.vf_coef, spec.max_grad_norm), (0.01, 0.01, 0.5, 0.5));
        assert_eq!((spec.lr, spec.adam_eps), (2.5e-4, 1e-5));
        assert!(spec.clip_vloss && spec.anneal_lr && spec.norm_adv);
        assert_eq!((spec.batch_size(), spec.minibatch_size()), (4096, 1024));
    }

    #[test]
    fn spec_check_names_each_invalid_field() {
        type Edit = fn(&mut PpoSpec);
        let cases: Vec<(&str, Edit)> = vec![
            ("envs", |s| s.envs = 0),
            ("steps", |s| s.steps = 0),
            ("minibatches", |s| s.minibatches = 0),
            ("epochs", |s| s.epochs = 0),
            ("minibatches", |s| s.minibatches = 3),
            ("minibatches", |s| s.minibatches = 4096),
            ("gamma", |s| s.gamma = 1.5),
            ("gamma", |s| s.gamma = -0.1),
            ("gamma", |s| s.gamma = f64::NAN),
            ("gae_lambda", |s| s.gae_lambda = 1.01),
            ("clip", |s| s.clip = 0.0),
            ("vf_coef", |s| s.vf_coef = -0.5),
            ("ent_coef", |s| s.ent_coef = -0.01),
            ("blend_ent_coef", |s| s.blend_ent_coef = -1.0),
            ("adam_eps", |s| s.adam_eps = -1e-5),
            ("lr", |s| s.lr = 0.0),
            ("max_grad_norm", |s| s.max_grad_norm = 0.0),
        ];
        for (field, edit) in cases {
            let mut spec = PpoSpec::default();
            edit(&mut spec);
            match spec.check("run.yaml") {
                Err(Error::Config { file, field: f, .. }) => {
                    assert_eq!(file, "run.yaml");
                    assert_eq!(f, format!("ppo.{field}"), "{spec:?}");
                }
                other => panic!("{field}: expected a config error, got {other:?}"),
            }
        }
        // Without advantage normalisation a minibatch of one sample is allowed.
        let spec = PpoSpec { envs: 2, steps: 2, minibatches: 4, norm_adv: false, ..PpoSpec::default() };
        spec.check("run.yaml").expect("valid");
        // Boundary values are accepted.
        let spec = PpoSpec { gamma: 1.0, gae_lambda: 0.0, ent_coef: 0.0, ..PpoSpec::default() };
        spec.check("run.yaml").expect("valid");
    }

    #[test]
    fn spec_yaml_round_trip_and_unknown_field() {
        let spec = PpoSpec { envs: 8, gamma: 0.9, clip_vloss: false, seed: 42, ..PpoSpec::default() };
        let text = crate::config::to_yaml(&spec).expect("yaml");
        let back: PpoSpec = crate::config::parse_yaml("ppo.yaml", &text).expect("parse");
        assert_eq!(back, spec);
        let partial: PpoSpec = crate::config::parse_yaml("ppo.yaml", "envs: 4\nlr: 0.001\n").expect("parse");
        assert_eq!(partial, PpoSpec { envs: 4, lr: 0.001, ..PpoSpec::default() });
        let err = crate::config::parse_yaml::<PpoSpec>("ppo.yaml", "envs: 4\nnum_envs: 8\n").expect_err("unknown field");
        let msg = err.to_string();
        assert!(msg.contains("ppo.yaml") && msg.contains("num_envs"), "{msg}");
    }
}
