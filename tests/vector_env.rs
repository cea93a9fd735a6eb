//! Vectorised envs: worker processes give exactly the in-process results, episodes auto-reset
//! with their statistics, and a broken worker is reported instead of hanging.

use groundrl::config::Config;
use groundrl::env::vector::{VecEnv, Workers};
use groundrl::env::{EnvSpec, RewardMode};
use groundrl::objects::Game;

fn spec() -> EnvSpec {
    EnvSpec { max_episode_steps: Some(7), reward: RewardMode::Shaped { goal: 20.0, points: 1.0 }, ..Default::default() }
}

#[test]
fn workers_match_in_process_and_episodes_auto_reset() {
    let config = Config::builtin("kangaroo").unwrap();
    let exe = std::path::PathBuf::from(env!("CARGO_BIN_EXE_groundrl"));
    let make = |w: &Workers| VecEnv::new(Game::Kangaroo, &spec(), &config.layout, &config.spec.objects, 3, 10, w).unwrap();
    let mut local = make(&Workers::InProcess);
    let mut remote = make(&Workers::Processes { count: 2, exe });
    let (a, b) = (local.reset().unwrap(), remote.reset().unwrap());
    assert_eq!(a, b);
    assert!(a.iter().all(|o| o.frames.is_none()), "no frames unless asked for");
    let mut episodes = 0;
    for t in 0..20 {
        let actions: Vec<usize> = (0..3).map(|i| (t * 7 + i * 5) % 18).collect();
        let a = local.step(&actions).unwrap();
        let b = remote.step(&actions).unwrap();
        assert_eq!(a, b, "step {t}");
        for o in &a {
            assert_eq!(o.state.len(), 40 * 4);
            assert_eq!(o.state[0], 1.0, "the player is always present in Kangaroo");
            if let Some(ep) = &o.episode {
                assert_eq!(ep.length, 7, "the cap ends episodes after 7 steps");
                assert!(o.truncated);
                episodes += 1;
            }
        }
    }
    assert_eq!(episodes, 3 * 2, "each env finished two capped episodes in 20 steps");
    assert!(local.step(&[0, 1]).is_err(), "wrong number of actions");
}

#[test]
fn a_broken_worker_is_reported_not_waited_for() {
    let config = Config::builtin("seaquest").unwrap();
    let err = VecEnv::new(Game::Seaquest, &spec(), &config.layout, &config.spec.objects, 2, 0, &Workers::Processes { count: 2, exe: "/bin/false".into() })
        .err()
        .expect("a worker that exits at once fails the vector env")
        .to_string();
    assert!(err.contains("env worker for envs 1..2 failed"), "{err}");
    // A worker whose envs cannot be built reports why.
    let bad = EnvSpec { modifications: vec!["no_such_modification".into()], ..spec() };
    let exe = std::path::PathBuf::from(env!("CARGO_BIN_EXE_groundrl"));
    let err = VecEnv::new(Game::Seaquest, &bad, &config.layout, &config.spec.objects, 2, 0, &Workers::Processes { count: 2, exe }).err().unwrap().to_string();
    assert!(err.contains("unknown seaquest modification 'no_such_modification'"), "{err}");
}

#[test]
fn frames_and_blendrls_wrappers_work_across_workers() {
    use groundrl::env::frames::FrameSpec;
    let config = Config::builtin("seaquest").unwrap();
    let spec = EnvSpec { frames: Some(FrameSpec::default()), noop_max: 30, fire_reset: true, episodic_life: true, clip_reward: true, ..Default::default() };
    let exe = std::path::PathBuf::from(env!("CARGO_BIN_EXE_groundrl"));
    let make = |w: &Workers| VecEnv::new(Game::Seaquest, &spec, &config.layout, &config.spec.objects, 2, 4, w).unwrap();
    let mut local = make(&Workers::InProcess);
    let mut remote = make(&Workers::Processes { count: 2, exe });
    let first = local.reset().unwrap();
    assert!(first == remote.reset().unwrap(), "workers and in-process differ after reset");
    let f0 = first[0].frames.clone().expect("frames are produced when asked for");
    assert_eq!(f0.len(), 4 * 84 * 84);
    // The reset wrappers (no-ops, FIRE, UP) already pushed observations after the reset frame.
    assert!(f0[..84 * 84] != f0[3 * 84 * 84..], "the stack holds the frames of the reset wrappers' steps");
    let mut plain = VecEnv::new(Game::Seaquest, &EnvSpec { frames: Some(FrameSpec::default()), ..Default::default() }, &config.layout, &config.spec.objects, 1, 4, &Workers::InProcess).unwrap();
    let p0 = plain.reset().unwrap().remove(0).frames.unwrap();
    assert!(p0[..84 * 84] == p0[3 * 84 * 84..], "without reset wrappers the stack holds four copies of the reset frame");
    let mut last = f0.clone();
    for t in 0..40 {
        let actions = [(t * 3) % 18, (t * 5 + 1) % 18];
        let a = local.step(&actions).unwrap();
        assert!(a == remote.step(&actions).unwrap(), "step {t}: workers and in-process differ");
        assert!(a.iter().all(|o| o.reward == 0.0 || o.reward == 1.0 || o.reward == -1.0), "clipped rewards");
        last = a[0].frames.clone().unwrap();
    }
    assert!(last != f0, "the picture changes as the game runs");
    // The sea is not black: the observation has a real picture in it.
    assert!(last.iter().filter(|v| **v > 30).count() > 1000);
}
