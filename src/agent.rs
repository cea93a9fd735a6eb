//! The hybrid agent of Section 4.2.1 (Tables 5.1–5.3): a neural actor and critic on a shared
//! Nature CNN over 4×84×84 frames, the logic actor (reasoning over the policy program with its
//! valuations), the logic critic MLP (4·E → 120 → 60 → 1) over the object state, and the
//! blending module (reasoning over the blending program) giving β. The hybrid policy is Eq. 4.1,
//!
//!   π(a | s) = β · π_neural(a | s) + (1 − β) · π_logic(a | s),
//!
//! the hybrid value Eq. 4.2, V = β · V_neural + (1 − β) · V_logic, and the blender entropy
//! Eq. 4.3, H_B = −β ln β − (1 − β) ln(1 − β).
//!
//! Parameters live in separate groups ([`GROUPS`]) so that any group can be frozen (not handed to
//! the optimizer) or saved and loaded on its own. Differences to BlendRL's code: the CNN sees
//! pixels divided by 255 on both the actor and the critic path (BlendRL's actor path skips the
//! division, blendrl.md §5.1), and β is the blending program's π(neural_agent) of Eq. 2.24.

use candle_core::{DType, Device, Module, Tensor, Var, D};
use candle_nn::{Conv2d, Conv2dConfig, Linear, VarBuilder, VarMap};
use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::error::{check_shape, Error, Result};
use crate::layout::FEATURES;
use crate::logic_policy::{sorted_vars, LogicModule, Role};
use crate::ops::{conv2d_with, ConvKernel};
use crate::rng::SplitMix64;

/// Number of ALE actions.
pub const ACTIONS: usize = 18;

/// The parameter groups, by name.
pub const GROUPS: [&str; 6] = ["valuations", "logic_actor", "blender_valuations", "blender", "neural", "logic_critic"];

/// Which policies act (BlendRL's `actor_mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActorMode {
    /// β fixed at 0: the logic policy alone, no neural forward or backward (stage 1).
    Logic,
    /// β from the blending module (stage 2).
    Hybrid,
    /// β fixed at 1: the neural policy alone (the "Neural" baseline of Tables 5.4/5.5).
    Neural,
}

impl ActorMode {
    /// Whether this mode needs frames (the CNN runs).
    pub fn needs_frames(self) -> bool {
        self != ActorMode::Logic
    }
}

/// The Nature CNN of Table 5.1 with its actor and critic heads.
pub struct NatureCnn {
    convs: [Conv2d; 3],
    fc: Linear,
    actor: Linear,
    critic: Linear,
}

/// Frames the CNN takes: a stack of 4 grayscale 84×84 images.
pub const FRAME_SHAPE: [usize; 3] = [4, 84, 84];

impl NatureCnn {
    /// Builds the network with parameters under `vb` (`conv0..2`, `fc`, `actor`, `critic`).
    pub fn new(vb: VarBuilder) -> Result<NatureCnn> {
        let conv = |i: usize, c_in, c_out, k, stride| {
            let cfg = Conv2dConfig { stride, ..Default::default() };
            candle_nn::conv2d(c_in, c_out, k, cfg, vb.pp(format!("conv{i}")))
        };
        Ok(NatureCnn {
            convs: [conv(0, 4, 32, 8, 4)?, conv(1, 32, 64, 4, 2)?, conv(2, 64, 64, 3, 1)?],
            fc: candle_nn::linear(3136, 512, vb.pp("fc"))?,
            actor: candle_nn::linear(512, ACTIONS, vb.pp("actor"))?,
            critic: candle_nn::linear(512, 1, vb.pp("critic"))?,
        })
    }

    /// Action logits [B, 18] and values [B] from frames [B, 4, 84, 84] with pixels in 0..=255.
    ///
    /// The convolutions run our im2col/gemm kernels ([`crate::ops::conv2d`]) on the CPU, which
    /// compute no gradient for the frames.
    pub fn forward(&self, frames: &Tensor) -> Result<(Tensor, Tensor)> {
        self.forward_with(frames, ConvKernel::default())
    }

    /// [`NatureCnn::forward`] with the convolution kernel chosen by `kernel` (benchmarks compare
    /// ours against candle's with it).
    pub fn forward_with(&self, frames: &Tensor, kernel: ConvKernel) -> Result<(Tensor, Tensor)> {
        check_shape("neural observation", frames, &[None, Some(4), Some(84), Some(84)])?;
        let mut h = (frames.to_dtype(DType::F32)? / 255.0)?;
        for conv in &self.convs {
            h = conv2d_with(&h, conv.weight(), conv.bias(), conv.config().stride, kernel)?.relu()?;
        }
        let h = self.fc.forward(&h.flatten_from(1)?)?.relu()?; // [B, 512]
        let logits = self.actor.forward(&h)?; // [B, 18]
        let value = self.critic.forward(&h)?.squeeze(1)?; // [B]
        Ok((logits, value))
    }
}

/// The logic critic of Table 5.2: an MLP over the flattened object state [B, E·4].
pub struct LogicCritic {
    layers: Vec<Linear>,
    input: usize,
}

impl LogicCritic {
    /// `4·E → 120 → 60 → 1` with parameters `fc0`, `fc1`, `out` under `vb`.
    pub fn new(rows: usize, vb: VarBuilder) -> Result<LogicCritic> {
        let input = rows * FEATURES;
        let layers = vec![
            candle_nn::linear(input, 120, vb.pp("fc0"))?,
            candle_nn::linear(120, 60, vb.pp("fc1"))?,
            candle_nn::linear(60, 1, vb.pp("out"))?,
        ];
        Ok(LogicCritic { layers, input })
    }

    /// Values [B] from states [B, E, D] (raw scene coordinates, as BlendRL).
    pub fn forward(&self, state: &Tensor) -> Result<Tensor> {
        let b = state.dim(0)?;
        let mut h = state.reshape((b, self.input))?;
        for (i, layer) in self.layers.iter().enumerate() {
            h = layer.forward(&h)?;
            if i + 1 < self.layers.len() {
                h = h.relu()?;
            }
        }
        Ok(h.squeeze(1)?)
    }
}

/// What the agent computes for a batch.
#[derive(Debug, Clone)]
pub struct AgentOutput {
    /// The hybrid action distribution of Eq. 4.1, [B, 18].
    pub probs: Tensor,
    /// The hybrid value of Eq. 4.2, [B].
    pub value: Tensor,
    /// The blending weight β of the neural policy, [B].
    pub beta: Tensor,
    /// The blender entropy of Eq. 4.3, [B] (zero when β is fixed).
    pub blend_entropy: Tensor,
}

/// The hybrid agent: all modules and their parameter groups.
pub struct Agent {
    /// Which policies act.
    pub mode: ActorMode,
    /// The logic actor (policy program).
    pub policy: LogicModule,
    /// The blending module (hybrid mode only).
    pub blender: Option<LogicModule>,
    /// The neural actor and critic (hybrid and neural modes).
    pub neural: Option<NatureCnn>,
    /// The logic critic.
    pub critic: LogicCritic,
    neural_map: VarMap,
    critic_map: VarMap,
    device: Device,
}

impl Agent {
    /// Builds the agent of a config for `mode`, every parameter initialised from `seed`.
    pub fn new(config: &Config, mode: ActorMode, seed: u64, device: &Device) -> Result<Agent> {
        let dtype = DType::F32;
        let policy = LogicModule::new(config, Role::Policy, device, dtype)?;
        policy.valuations.reseed(seed ^ 0x01)?;
        let blender = if mode == ActorMode::Hybrid {
            let b = LogicModule::new(config, Role::Blending, device, dtype)?;
            b.valuations.reseed(seed ^ 0x02)?;
            Some(b)
        } else {
            None
        };
        let neural_map = VarMap::new();
        let neural = if mode.needs_frames() {
            let net = NatureCnn::new(VarBuilder::from_varmap(&neural_map, dtype, device))?;
            orthogonal_init(&neural_map, seed ^ 0x03)?;
            Some(net)
        } else {
            None
        };
        let critic_map = VarMap::new();
        let critic = LogicCritic::new(config.layout.num_rows(), VarBuilder::from_varmap(&critic_map, dtype, device))?;
        crate::valuation::seeded_init(&critic_map, seed ^ 0x04)?;
        Ok(Agent { mode, policy, blender, neural, critic, neural_map, critic_map, device: device.clone() })
    }

    /// The device the agent computes on.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// The hybrid distribution, value, β and blender entropy for states [B, E, D] and, when the
    /// mode needs them, frames [B, 4, 84, 84].
    pub fn forward(&self, state: &Tensor, frames: Option<&Tensor>) -> Result<AgentOutput> {
        let b = state.dim(0)?;
        let zeros = || Tensor::zeros(b, DType::F32, &self.device);
        let neural = |frames: Option<&Tensor>| -> Result<(Tensor, Tensor)> {
            let net = self.neural.as_ref().ok_or_else(|| Error::Invalid("this agent has no neural policy".into()))?;
            let frames = frames.ok_or_else(|| Error::Invalid("the neural policy needs frames; enable env.frames".into()))?;
            let (logits, value) = net.forward(frames)?;
            Ok((candle_nn::ops::softmax(&logits, D::Minus1)?, value))
        };
        match self.mode {
            ActorMode::Logic => {
                let probs = self.policy.forward(state)?.probs;
                let value = self.critic.forward(state)?;
                Ok(AgentOutput { probs, value, beta: zeros()?, blend_entropy: zeros()? })
            }
            ActorMode::Neural => {
                let (probs, value) = neural(frames)?;
                Ok(AgentOutput { probs, value, beta: zeros()?.affine(0.0, 1.0)?, blend_entropy: zeros()? })
            }
            ActorMode::Hybrid => {
                let blender = self.blender.as_ref().ok_or_else(|| Error::Invalid("hybrid agent without blender".into()))?;
                let beta = blender.forward(state)?.probs.narrow(1, 0, 1)?; // [B, 1]
                let (neural_probs, neural_value) = neural(frames)?;
                let logic_probs = self.policy.forward(state)?.probs;
                let one_minus = beta.affine(-1.0, 1.0)?;
                let probs = (neural_probs.broadcast_mul(&beta)? + logic_probs.broadcast_mul(&one_minus)?)?;
                let beta = beta.squeeze(1)?;
                let one_minus = one_minus.squeeze(1)?;
                let value = ((&beta * &neural_value)? + (&one_minus * self.critic.forward(state)?)?)?;
                let blend_entropy = crate::ppo::blend_entropy(&beta)?;
                Ok(AgentOutput { probs, value, beta, blend_entropy })
            }
        }
    }

    /// The logic module of a role: the logic actor, or the blender (hybrid mode only).
    pub fn module(&self, role: Role) -> Option<&LogicModule> {
        match role {
            Role::Policy => Some(&self.policy),
            Role::Blending => self.blender.as_ref(),
        }
    }

    /// Every parameter group by name (see [`GROUPS`]); groups a mode lacks are empty.
    pub fn groups(&self) -> Vec<(&'static str, &VarMap)> {
        let [(_, pv), (_, pw)] = self.policy.groups();
        let mut groups = vec![("valuations", pv), ("logic_actor", pw)];
        if let Some(b) = &self.blender {
            let [(_, bv), (_, bw)] = b.groups();
            groups.push(("blender_valuations", bv));
            groups.push(("blender", bw));
        }
        if self.neural.is_some() {
            groups.push(("neural", &self.neural_map));
        }
        groups.push(("logic_critic", &self.critic_map));
        groups
    }

    /// The trainable parameters by group, leaving out the groups named in `frozen` (and fixed
    /// clause weights, which are never trainable).
    pub fn trainable(&self, frozen: &[String]) -> Vec<(String, Vec<Var>)> {
        let keep = |g: &str| !frozen.iter().any(|f| f == g);
        let mut out = Vec::new();
        let mut push = |name: &str, vars: Vec<Var>| {
            if keep(name) && !vars.is_empty() {
                out.push((name.to_string(), vars));
            }
        };
        let module_vars = |m: &LogicModule| (sorted_vars(m.valuations.varmap()), m.trainable_weights().into_iter().collect::<Vec<Var>>());
        let (pv, pw) = module_vars(&self.policy);
        push("valuations", pv);
        push("logic_actor", pw);
        if let Some(b) = &self.blender {
            let (bv, bw) = module_vars(b);
            push("blender_valuations", bv);
            push("blender", bw);
        }
        if self.neural.is_some() {
            push("neural", sorted_vars(&self.neural_map));
        }
        push("logic_critic", sorted_vars(&self.critic_map));
        out
    }
}

/// Orthogonal initialisation as CleanRL's Atari network: gain √2 for the trunk, 0.01 for the
/// actor head, 1 for the critic head, biases 0; seeded, so runs are reproducible.
fn orthogonal_init(map: &VarMap, seed: u64) -> Result<()> {
    let data = map.data().lock().map_err(|_| Error::Invalid("parameter map poisoned".into()))?;
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    let mut rng = SplitMix64::new(seed);
    for name in names {
        let var = &data[name];
        let values = if name.ends_with(".bias") {
            vec![0f32; var.elem_count()]
        } else {
            let gain = if name.starts_with("actor") {
                0.01
            } else if name.starts_with("critic") {
                1.0
            } else {
                std::f64::consts::SQRT_2
            };
            let rows = var.dims()[0];
            orthogonal(rows, var.elem_count() / rows, gain, &mut rng)
        };
        var.set(&Tensor::from_vec(values, var.dims(), var.device())?)?;
    }
    Ok(())
}

/// A `rows × cols` matrix (row-major) with orthonormal rows (rows ≤ cols) or columns, times `gain`.
pub fn orthogonal(rows: usize, cols: usize, gain: f64, rng: &mut SplitMix64) -> Vec<f32> {
    let (n, len) = (rows.min(cols), rows.max(cols));
    let mut vecs: Vec<Vec<f64>> = Vec::with_capacity(n);
    while vecs.len() < n {
        let mut v: Vec<f64> = (0..len).map(|_| normal(rng)).collect();
        for u in &vecs {
            let d: f64 = u.iter().zip(&v).map(|(a, b)| a * b).sum();
            v.iter_mut().zip(u).for_each(|(x, y)| *x -= d * y);
        }
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm > 1e-8 {
            v.iter_mut().for_each(|x| *x /= norm);
            vecs.push(v);
        }
    }
    let mut out = vec![0f32; rows * cols];
    for (i, v) in vecs.iter().enumerate() {
        for (j, x) in v.iter().enumerate() {
            let (r, c) = if rows <= cols { (i, j) } else { (j, i) };
            out[r * cols + c] = (x * gain) as f32;
        }
    }
    out
}

/// A standard normal draw (Box–Muller).
fn normal(rng: &mut SplitMix64) -> f64 {
    let u1 = rng.next_f64().max(1e-300);
    let u2 = rng.next_f64();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Samples one action per row of probabilities [B][A] (read from the device once by the
/// caller, who also needs them for the log-probabilities) with `rng`.
pub fn sample_actions(probs: &[Vec<f32>], rng: &mut SplitMix64) -> Vec<usize> {
    probs
        .iter()
        .map(|p| {
            let total: f64 = p.iter().map(|&x| f64::from(x)).sum();
            let mut u = rng.next_f64() * total;
            for (a, &x) in p.iter().enumerate() {
                u -= f64::from(x);
                if u < 0.0 {
                    return a;
                }
            }
            p.iter().rposition(|&x| x > 0.0).unwrap_or(0)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orthogonal_rows_and_columns_are_orthonormal() {
        let mut rng = SplitMix64::new(3);
        for (rows, cols) in [(4, 9), (9, 4), (5, 5)] {
            let m = orthogonal(rows, cols, 2.0, &mut rng);
            let (n, by_rows) = if rows <= cols { (rows, true) } else { (cols, false) };
            for i in 0..n {
                for j in 0..n {
                    let dot: f64 = if by_rows {
                        (0..cols).map(|c| f64::from(m[i * cols + c]) * f64::from(m[j * cols + c])).sum()
                    } else {
                        (0..rows).map(|r| f64::from(m[r * cols + i]) * f64::from(m[r * cols + j])).sum()
                    };
                    let want = if i == j { 4.0 } else { 0.0 };
                    assert!((dot - want).abs() < 1e-5, "{rows}x{cols} ({i},{j}): {dot}");
                }
            }
        }
    }

    #[test]
    fn sampling_follows_the_distribution() {
        let probs = vec![vec![0.0f32, 0.25, 0.75], vec![1.0, 0.0, 0.0]];
        let mut rng = SplitMix64::new(1);
        let mut counts = [0usize; 3];
        for _ in 0..4000 {
            let a = sample_actions(&probs, &mut rng);
            assert_eq!(a[1], 0);
            counts[a[0]] += 1;
        }
        assert_eq!(counts[0], 0);
        let share = counts[2] as f64 / 4000.0;
        assert!((share - 0.75).abs() < 0.03, "{share}");
    }
}
