//! Checkpoints: a round trip restores every parameter; a checkpoint that does not match the
//! config is refused with a message naming what differs.

use candle_core::{DType, Device, Tensor};
use groundrl::checkpoint;
use groundrl::config::{Config, Origin};
use groundrl::logic_policy::{LogicModule, Role};

fn probe(m: &LogicModule) -> Vec<f32> {
    let mut s = vec![0f32; 40 * 4];
    s[..4].copy_from_slice(&[1.0, 60.0, 160.0, 0.0]);
    s[14 * 4..14 * 4 + 4].copy_from_slice(&[1.0, 136.0, 149.0, 0.0]);
    let t = Tensor::from_vec(s, (1, 40, 4), &Device::Cpu).unwrap();
    m.forward(&t).unwrap().probs.to_vec2::<f32>().unwrap().remove(0)
}

#[test]
fn round_trip_restores_all_parameters_and_mismatches_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ckpt/step_1.safetensors");
    let config = Config::builtin("kangaroo").unwrap();
    let a = LogicModule::new(&config, Role::Policy, &Device::Cpu, DType::F32).unwrap();
    a.valuations.reseed(1).unwrap();
    let groups = a.groups();
    let extra = [("step".to_string(), "1".to_string())].into_iter().collect();
    checkpoint::save(&path, &config, &groups, &extra).unwrap();
    assert!(!dir.path().join("ckpt/step_1.safetensors.tmp").exists(), "written atomically");

    let b = LogicModule::new(&config, Role::Policy, &Device::Cpu, DType::F32).unwrap();
    b.valuations.reseed(2).unwrap();
    assert_ne!(probe(&a), probe(&b));
    let loaded = checkpoint::load(&path, &config, &b.groups(), &Device::Cpu).unwrap();
    assert_eq!(probe(&a), probe(&b));
    assert_eq!(loaded.extra.get("step").map(String::as_str), Some("1"));
    assert!(loaded.config_yaml.contains("game: kangaroo"));

    // Another game.
    let sea = Config::builtin("seaquest").unwrap();
    let s = LogicModule::new(&sea, Role::Policy, &Device::Cpu, DType::F32).unwrap();
    let err = checkpoint::load(&path, &sea, &s.groups(), &Device::Cpu).unwrap_err().to_string();
    assert!(err.contains("different game ('kangaroo')") && err.contains("step_1.safetensors"), "{err}");

    // Same game, another architecture of the valuation MLPs.
    let mut spec = config.spec.clone();
    spec.valuation_mlp.hidden = vec![16];
    let small = Config::from_spec("small", spec, Origin::Builtin).unwrap();
    let m = LogicModule::new(&small, Role::Policy, &Device::Cpu, DType::F32).unwrap();
    let err = checkpoint::load(&path, &small, &m.groups(), &Device::Cpu).unwrap_err().to_string();
    assert!(err.contains("parameter 'valuations/") && (err.contains("shape") || err.contains("lacks")), "{err}");

    // Same game, BlendRL's rule set.
    let mut spec = config.spec.clone();
    spec.programs.policy = "rules/kangaroo/blendrl/policy.lp".into();
    let other = Config::from_spec("blendrl", spec, Origin::Builtin).unwrap();
    let m = LogicModule::new(&other, Role::Policy, &Device::Cpu, DType::F32).unwrap();
    let err = checkpoint::load(&path, &other, &m.groups(), &Device::Cpu).unwrap_err().to_string();
    assert!(err.contains("different policy program"), "{err}");

    // Not a checkpoint at all.
    let junk = dir.path().join("junk.safetensors");
    std::fs::write(&junk, b"not a checkpoint").unwrap();
    let err = checkpoint::load(&junk, &config, &b.groups(), &Device::Cpu).unwrap_err().to_string();
    assert!(err.contains("junk.safetensors") && err.contains("not a safetensors file"), "{err}");
}
