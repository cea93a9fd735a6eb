//! The hybrid agent (Section 4.2.1): Eq. 4.1–4.3 recomputed from the parts, parameter groups
//! and freezing, on the shipped Kangaroo config.

use candle_core::{DType, Device, Tensor};
use groundrl::agent::{ActorMode, Agent};
use groundrl::config::Config;

fn inputs(config: &Config, b: usize) -> (Tensor, Tensor) {
    let rows = config.layout.num_rows();
    let mut state = vec![0f32; b * rows * 4];
    for s in 0..b {
        // The player and two ladders are visible, at sample-dependent places.
        for (row, x, y) in [(0, 30.0 + 20.0 * s as f32, 140.0), (config.layout.category("Ladder").unwrap().rows().start, 136.0, 149.0), (config.layout.category("Ladder").unwrap().rows().start + 1, 24.0, 102.0)] {
            let i = (s * rows + row) * 4;
            state[i..i + 4].copy_from_slice(&[1.0, x, y, 0.0]);
        }
    }
    let state = Tensor::from_vec(state, (b, rows, 4), &Device::Cpu).unwrap();
    let frames = Tensor::rand(0f32, 255.0, (b, 4, 84, 84), &Device::Cpu).unwrap().to_dtype(DType::U8).unwrap();
    (state, frames)
}

fn rows_sum_to_one(p: &Tensor) {
    for row in p.to_vec2::<f32>().unwrap() {
        let s: f32 = row.iter().sum();
        assert!((s - 1.0).abs() < 1e-5, "{row:?}");
    }
}

#[test]
fn hybrid_policy_and_value_blend_the_parts() {
    let config = Config::builtin("kangaroo").unwrap();
    let agent = Agent::new(&config, ActorMode::Hybrid, 7, &Device::Cpu).unwrap();
    let (state, frames) = inputs(&config, 3);
    let out = agent.forward(&state, Some(&frames)).unwrap();
    rows_sum_to_one(&out.probs);
    assert_eq!(out.probs.dims(), &[3, 18]);
    // Recompute Eq. 4.1 and 4.2 from the modules.
    let beta: Vec<f32> = agent.blender.as_ref().unwrap().forward(&state).unwrap().probs.to_vec2::<f32>().unwrap().iter().map(|r| r[0]).collect();
    let logic = agent.policy.forward(&state).unwrap().probs.to_vec2::<f32>().unwrap();
    let (logits, v_n) = agent.neural.as_ref().unwrap().forward(&frames).unwrap();
    let neural = candle_nn::ops::softmax(&logits, 1).unwrap().to_vec2::<f32>().unwrap();
    let v_n: Vec<f32> = v_n.to_vec1().unwrap();
    let v_l: Vec<f32> = agent.critic.forward(&state).unwrap().to_vec1().unwrap();
    let probs = out.probs.to_vec2::<f32>().unwrap();
    let value: Vec<f32> = out.value.to_vec1().unwrap();
    let got_beta: Vec<f32> = out.beta.to_vec1().unwrap();
    let h_b: Vec<f32> = out.blend_entropy.to_vec1().unwrap();
    for s in 0..3 {
        let b = beta[s];
        assert!((got_beta[s] - b).abs() < 1e-6 && b > 0.0 && b < 1.0);
        for a in 0..18 {
            let want = b * neural[s][a] + (1.0 - b) * logic[s][a];
            assert!((probs[s][a] - want).abs() < 1e-6, "sample {s} action {a}: {} vs {want}", probs[s][a]);
        }
        assert!((value[s] - (b * v_n[s] + (1.0 - b) * v_l[s])).abs() < 1e-5);
        let want_h = -(b * b.ln() + (1.0 - b) * (1.0 - b).ln());
        assert!((h_b[s] - want_h).abs() < 1e-5, "{} vs {want_h}", h_b[s]);
    }
    // The logic actor puts no mass on actions its heads do not name (e.g. FIRE).
    assert!(logic.iter().all(|r| r[1] == 0.0));
}

#[test]
fn logic_and_neural_modes_fix_beta() {
    let config = Config::builtin("kangaroo").unwrap();
    let (state, frames) = inputs(&config, 2);
    let logic = Agent::new(&config, ActorMode::Logic, 1, &Device::Cpu).unwrap();
    assert!(logic.neural.is_none() && logic.blender.is_none(), "stage 1 builds no CNN and no blender");
    let out = logic.forward(&state, None).unwrap();
    rows_sum_to_one(&out.probs);
    assert_eq!(out.beta.to_vec1::<f32>().unwrap(), vec![0.0, 0.0]);
    assert_eq!(out.value.to_vec1::<f32>().unwrap(), logic.critic.forward(&state).unwrap().to_vec1::<f32>().unwrap());
    let neural = Agent::new(&config, ActorMode::Neural, 1, &Device::Cpu).unwrap();
    let out = neural.forward(&state, Some(&frames)).unwrap();
    assert_eq!(out.beta.to_vec1::<f32>().unwrap(), vec![1.0, 1.0]);
    let err = neural.forward(&state, None).unwrap_err().to_string();
    assert!(err.contains("needs frames"), "{err}");
}

#[test]
fn groups_can_be_frozen_and_seeds_reproduce() {
    let config = Config::builtin("kangaroo").unwrap();
    let agent = Agent::new(&config, ActorMode::Hybrid, 3, &Device::Cpu).unwrap();
    let names: Vec<&str> = agent.groups().iter().map(|(n, _)| *n).collect();
    assert_eq!(names, groundrl::agent::GROUPS.to_vec());
    let all: Vec<String> = agent.trainable(&[]).into_iter().map(|(n, _)| n).collect();
    // Policy clause weights are fixed by the config (Section 5.1.3), blender weights learnable.
    assert_eq!(all, ["valuations", "blender_valuations", "blender", "neural", "logic_critic"]);
    let stage2: Vec<String> = agent.trainable(&["valuations".into(), "logic_actor".into()]).into_iter().map(|(n, _)| n).collect();
    assert_eq!(stage2, ["blender_valuations", "blender", "neural", "logic_critic"]);
    // Same seed, same parameters; another seed, other parameters.
    let (state, frames) = inputs(&config, 2);
    let value = |seed| Agent::new(&config, ActorMode::Hybrid, seed, &Device::Cpu).unwrap().forward(&state, Some(&frames)).unwrap().value.to_vec1::<f32>().unwrap();
    assert_eq!(value(3), agent.forward(&state, Some(&frames)).unwrap().value.to_vec1::<f32>().unwrap());
    assert_ne!(value(3), value(4));
}
