//! The Atari environments on the real ROMs: HackAtari's modifications and step loop reproduce
//! recorded HackAtari 0.0.6 runs (RAM, reward and objects at every step), and the goal detectors
//! fire on the scripted runs that reach the goals.

use std::io::BufRead;

use groundrl::env::modifications::Modification;
use groundrl::env::{AtariEnv, EnvSpec, RewardMode};
use groundrl::objects::Game;
use serde_json::Value;

fn fixture(name: &str) -> Vec<Value> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/objects").join(format!("{name}.jsonl.gz"));
    let f = flate2::read::GzDecoder::new(std::fs::File::open(path).unwrap());
    std::io::BufReader::new(f).lines().map(|l| serde_json::from_str(&l.unwrap()).unwrap()).collect()
}

/// Replays a recorded run; returns the agent steps at which a goal was counted, and those at
/// which a diver was picked up.
fn replay(name: &str, game: Game, mods: Vec<Modification>, spec: EnvSpec) -> (Vec<usize>, Vec<usize>) {
    let lines = fixture(name);
    let seed = lines[0]["seed"].as_u64().unwrap();
    let mut env = AtariEnv::with_modifications(game, &EnvSpec { hud: true, ..spec }, seed, mods).unwrap();
    let mut goals = Vec::new();
    let mut divers = Vec::new();
    let mut step = 0;
    for (n, line) in lines.iter().enumerate().skip(1) {
        if line["kind"] == "reset" {
            env.reset().unwrap();
        } else {
            let r = env.step(line["action"].as_u64().unwrap() as usize).unwrap();
            step += 1;
            assert_eq!(r.game_reward as f64, line["reward"].as_f64().unwrap(), "{name} line {}: reward", n + 1);
            assert_eq!(r.terminated, line["terminated"].as_bool().unwrap(), "{name} line {}: terminated", n + 1);
            if r.goals > 0 {
                goals.push(step);
            }
            divers.extend(std::iter::repeat_n(step, r.divers as usize));
        }
        let want: Vec<u8> = line["ram"].as_array().unwrap().iter().map(|b| b.as_u64().unwrap() as u8).collect();
        assert_eq!(env.ram().to_vec(), want, "{name} line {}: RAM", n + 1);
        let objects = line["objects"].as_array().unwrap();
        for (slot, (got, want)) in env.objects().iter().zip(objects).enumerate() {
            assert_eq!(got.as_ref().map(|o| o.x), want.get(1).and_then(Value::as_i64).map(|x| x as i32), "{name} line {} slot {slot}", n + 1);
        }
    }
    (goals, divers)
}

#[test]
fn kangaroo_levels_and_the_scripted_climb_match_hackatari() {
    replay("kangaroo_level1_s3", Game::Kangaroo, vec![Modification::ChangeLevel(1)], EnvSpec::default());
    replay("kangaroo_level2_s4", Game::Kangaroo, vec![Modification::ChangeLevel(2)], EnvSpec::default());
    // HackAtari 0.0.6 clears only the first thrown-coconut slot: replay with its variant.
    let mods = vec![
        Modification::DisableMonkeys,
        Modification::DisableThrownCoconut { all: false },
        Modification::DisableCoconut,
        Modification::ChangeLevel(0),
    ];
    let spec = EnvSpec { reward: RewardMode::Shaped { goal: 20.0, points: 1.0 }, ..Default::default() };
    let (goals, divers) = replay("kangaroo_scripted_child", Game::Kangaroo, mods, spec);
    assert_eq!(goals, vec![357], "the child is reached once, at step 357 of the scripted run");
    assert!(divers.is_empty());
}

#[test]
fn seaquest_modifications_and_the_scripted_rescue_match_hackatari() {
    // HackAtari leaves enemy torpedoes: replay with its variant of disable_enemies.
    let hack_disable = Modification::DisableEnemies { missiles: false };
    replay("seaquest_stage1_s0", Game::Seaquest, vec![hack_disable], EnvSpec::default());
    replay("seaquest_oxygen_s1", Game::Seaquest, vec![Modification::UnlimitedOxygen], EnvSpec::default());
    let (goals, divers) = replay("seaquest_scripted_rescue", Game::Seaquest, vec![hack_disable, Modification::UnlimitedOxygen], EnvSpec::default());
    assert_eq!(goals, vec![398], "six divers surfaced once, at step 398 of the scripted run");
    assert_eq!(divers.len(), 6, "six divers picked up on the way: {divers:?}");
    assert!(divers.windows(2).all(|w| w[0] < w[1]) && divers[5] < 398, "{divers:?}");
}

#[test]
fn stage_settings_cap_repeat_and_shape_rewards() {
    // Stage 1 of Section 5.1.3: enemies off, goal-only reward, cap 3000 (here 5), action repeat 4.
    let spec = EnvSpec {
        modifications: vec!["disable_monkeys".into(), "disable_coconut".into(), "disable_thrown_coconut".into(), "change_level_0".into(), "randomize_kangaroo_position".into()],
        reward: RewardMode::Shaped { goal: 1.0, points: 0.0 },
        max_episode_steps: Some(5),
        action_repeat: 4,
        ..Default::default()
    };
    let mut env = AtariEnv::new(Game::Kangaroo, &spec, 3).unwrap();
    let mut starts = std::collections::BTreeSet::new();
    for _ in 0..6 {
        env.reset().unwrap();
        let mut steps = 0;
        loop {
            let r = env.step(0).unwrap();
            steps += 1;
            if steps == 1 {
                starts.insert(env.ram()[16]);
                assert!(env.objects()[2..10].iter().all(Option::is_none), "no monkeys or coconuts in stage 1");
            }
            assert_eq!(r.reward, 0.0, "no goal, no reward");
            if r.truncated || r.terminated {
                break;
            }
        }
        assert_eq!(steps, 5, "the episode cap cuts after 5 agent steps");
    }
    // The random start puts the kangaroo on floor 1 (row 12) or floor 2 (row 6) every episode.
    assert!(starts.iter().all(|r| *r == 12 || *r == 6) && starts.len() == 2, "{starts:?}");
    let err = AtariEnv::new(Game::Kangaroo, &EnvSpec { modifications: vec!["disable_monkey".into()], ..Default::default() }, 0).unwrap_err();
    assert!(err.to_string().contains("known: disable_monkeys"));
}

#[test]
fn reseeding_replays_the_same_episode() {
    let mut env = AtariEnv::new(Game::Seaquest, &EnvSpec::default(), 1).unwrap();
    let run = |env: &mut AtariEnv| -> Vec<[u8; 128]> {
        env.reset_with_seed(9).unwrap();
        (0..50).map(|t| {
            env.step([0, 1, 3, 5, 17][t % 5]).unwrap();
            *env.ram()
        }).collect()
    };
    let a = run(&mut env);
    let b = run(&mut env);
    assert!(a == b, "the same seed replays the same episode");
}
