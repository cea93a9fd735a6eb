//! Snapshots of environments on the real ROMs: restoring one into a fresh emulator, env or vector
//! env (built with another seed) reproduces every later output exactly, sticky actions, frame
//! caps, auto-resets, frame stacks and worker processes included; corrupted snapshots and
//! snapshots of another game or setup are refused with a clear error.

use groundrl::emulator::{Emulator, EmulatorSettings};
use groundrl::env::frames::FrameSpec;
use groundrl::env::vector::{EnvOutput, VecEnv, VecEnvSnapshot, Workers};
use groundrl::env::{AtariEnv, EnvSpec, RewardMode, StepResult};
use groundrl::objects::{Game, GameObject};
use groundrl::rng::SplitMix64;
use groundrl::Error;

/// `n` seeded pseudo-random ALE actions.
fn actions(seed: u64, n: usize) -> Vec<usize> {
    let mut rng = SplitMix64::new(seed);
    (0..n).map(|_| (rng.next_u64() % 18) as usize).collect()
}

/// Stage-1-like settings: goal-only reward, modifications, action repeat 4, sticky actions, and
/// caps small enough that episodes end inside the compared window.
fn stage1(game: Game) -> EnvSpec {
    let (modifications, max_frames, max_episode_steps): (&[&str], u32, Option<u32>) = match game {
        Game::Kangaroo => (&["disable_monkeys", "disable_coconut", "randomize_kangaroo_position"], 108_000, Some(20)),
        // Seaquest ends its episodes by ALE's frame cap (16 frames per agent step).
        Game::Seaquest => (&["disable_enemies"], 300, None),
    };
    EnvSpec {
        modifications: modifications.iter().map(|m| m.to_string()).collect(),
        reward: RewardMode::Shaped { goal: 1.0, points: 0.0 },
        max_frames,
        max_episode_steps,
        action_repeat: 4,
        repeat_action_probability: 0.25,
        ..Default::default()
    }
}

/// Frames on (and the HUD), with BlendRL's reset wrappers that use the env's random generator.
fn with_frames(game: Game) -> EnvSpec {
    EnvSpec { frames: Some(FrameSpec::default()), hud: true, noop_max: 5, max_episode_steps: Some(12), ..stage1(game) }
}

/// What one agent step of an env shows.
type Record = (StepResult, Vec<Option<GameObject>>, Vec<u8>, Option<Vec<u8>>);

/// Steps `env` through `acts`, resetting after every finished episode; returns every output and
/// the number of resets.
fn drive(env: &mut AtariEnv, acts: &[usize]) -> (Vec<Record>, usize) {
    let mut out = Vec::new();
    let mut resets = 0;
    for &a in acts {
        let r = env.step(a).unwrap();
        let done = r.terminated || r.truncated;
        out.push((r, env.objects().to_vec(), env.ram().to_vec(), env.observation()));
        if done {
            env.reset().unwrap();
            resets += 1;
            out.push((StepResult { reward: -1.0, game_reward: 0, terminated: false, truncated: false, goals: 0, episode_goals: 0, divers: 0, game_over: false }, env.objects().to_vec(), env.ram().to_vec(), env.observation()));
        }
    }
    (out, resets)
}

fn env_round_trip(game: Game, spec: &EnvSpec, before: usize, after: usize) {
    let mut env = AtariEnv::new(game, spec, 3).unwrap();
    env.reset().unwrap();
    drive(&mut env, &actions(1, before));
    let snap = env.snapshot().unwrap();
    let later = actions(2, after);
    let (want, resets) = drive(&mut env, &later);
    assert!(resets > 0, "{game:?}: an episode ends inside the compared window");

    let mut fresh = AtariEnv::new(game, spec, 77).unwrap();
    let (unrestored, _) = drive(&mut fresh, &later);
    assert!(unrestored != want, "{game:?}: another seed gives another run (the comparison means something)");
    let mut fresh = AtariEnv::new(game, spec, 77).unwrap();
    fresh.restore(&snap).unwrap();
    let (got, _) = drive(&mut fresh, &later);
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        let same = (g.0 == w.0, g.1 == w.1, g.2 == w.2, g.3 == w.3);
        assert!(g == w, "{game:?}: output {i} after the restore differs (same step result, objects, RAM, frames: {same:?}): {:?} vs {:?}", g.0, w.0);
    }
    assert_eq!(got.len(), want.len());
    // The snapshot itself is reproduced: restoring into the first env and stepping again.
    env.restore(&snap).unwrap();
    assert!(drive(&mut env, &later).0 == want, "{game:?}: restoring in place replays the same steps");
}

#[test]
fn emulator_restore_reproduces_sticky_actions_and_the_frame_cap() {
    for game in ["kangaroo", "seaquest"] {
        let settings = EmulatorSettings { repeat_action_probability: 0.25, max_frames: 400, ..Default::default() };
        let run = |e: &mut Emulator, acts: &[usize]| {
            let mut out = Vec::new();
            for &a in acts {
                let reward = e.act(a).unwrap();
                let (over, cut) = (e.game_over().unwrap(), e.truncated().unwrap());
                out.push((reward, e.ram().unwrap(), e.lives().unwrap(), over, cut, e.screen_grayscale().unwrap()));
                if over || cut {
                    e.reset(None).unwrap();
                }
            }
            out
        };
        let mut e = Emulator::new(game, &settings, 5).unwrap();
        run(&mut e, &actions(3, 150));
        let snap = e.snapshot().unwrap();
        let later = actions(4, 500);
        let want = run(&mut e, &later);
        assert!(want.iter().any(|o| o.4), "{game}: the frame cap truncates inside the window");
        let mut fresh = Emulator::new(game, &settings, 6).unwrap();
        fresh.restore(&snap).unwrap();
        let got = run(&mut fresh, &later);
        assert!(got == want, "{game}: frames after the restore differ");
        // The ALE refuses a state of another ROM and truncated bytes.
        let other = if game == "kangaroo" { "seaquest" } else { "kangaroo" };
        let mut o = Emulator::new(other, &settings, 0).unwrap();
        let err = o.restore(&snap).unwrap_err().to_string();
        assert!(err.contains(&format!("restoring a {other} state")) && err.contains("not a complete ALE state"), "{err}");
        assert!(fresh.restore(&snap[..snap.len() / 2]).is_err());
    }
}

/// The ALE keeps the action sticky actions repeat outside its own state: snapshots taken after
/// single frames (a quarter of them right after a frame that kept the previous action) must
/// still carry it.
#[test]
fn emulator_snapshots_carry_the_sticky_action() {
    let settings = EmulatorSettings { repeat_action_probability: 0.25, max_frames: 100_000, ..Default::default() };
    let mut e = Emulator::new("seaquest", &settings, 11).unwrap();
    let mut other = Emulator::new("seaquest", &settings, 12).unwrap();
    let acts = actions(6, 60 * 13);
    for _ in 0..60 {
        e.act(0).unwrap();
    }
    for (k, chunk) in acts.chunks(13).enumerate() {
        // A new action each frame, so that a repeated one shows.
        e.act(chunk[0]).unwrap();
        let snap = e.snapshot().unwrap();
        let run = |x: &mut Emulator| chunk[1..].iter().map(|&a| (x.act(a).unwrap(), x.ram().unwrap())).collect::<Vec<_>>();
        let want = run(&mut e);
        other.restore(&snap).unwrap();
        assert!(run(&mut other) == want, "snapshot {k}: the restored emulator repeats another action");
    }
}

#[test]
fn kangaroo_env_restore_continues_exactly_in_stage1_settings() {
    env_round_trip(Game::Kangaroo, &stage1(Game::Kangaroo), 13, 30);
}

#[test]
fn seaquest_env_restore_continues_exactly_in_stage1_settings() {
    env_round_trip(Game::Seaquest, &stage1(Game::Seaquest), 13, 30);
}

#[test]
fn kangaroo_env_restore_continues_exactly_with_frames() {
    env_round_trip(Game::Kangaroo, &with_frames(Game::Kangaroo), 8, 24);
}

#[test]
fn seaquest_env_restore_continues_exactly_with_frames() {
    env_round_trip(Game::Seaquest, &with_frames(Game::Seaquest), 8, 24);
}

#[test]
fn bad_env_snapshots_are_refused_and_leave_the_env_unchanged() {
    let spec = stage1(Game::Kangaroo);
    let mut env = AtariEnv::new(Game::Kangaroo, &spec, 1).unwrap();
    env.reset().unwrap();
    drive(&mut env, &actions(5, 5));
    let snap = env.snapshot().unwrap();
    assert!(snap.starts_with(b"groundrl-env-snapshot/1 kangaroo\n"), "the format starts with its version and game");
    let snapshot_err = |env: &mut AtariEnv, bytes: &[u8]| match env.restore(bytes) {
        Err(Error::Snapshot(m)) => m,
        other => panic!("expected a snapshot error, got {other:?}"),
    };

    let mut flipped = snap.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x40;
    assert!(snapshot_err(&mut env, &flipped).contains("checksum does not match"));
    for n in [0, 10, 30, snap.len() / 3, snap.len() - 1] {
        let m = snapshot_err(&mut env, &snap[..n]);
        assert!(m.contains("truncated") || m.contains("not a groundrl env snapshot") || m.contains("checksum"), "{n} bytes: {m}");
    }
    assert!(snapshot_err(&mut env, b"PK\x03\x04 some other file").contains("not a groundrl env snapshot"));
    let mut future = snap.clone();
    future[b"groundrl-env-snapshot/".len()] = b'9';
    assert!(snapshot_err(&mut env, &future).contains("unsupported version"));

    let mut seaquest = AtariEnv::new(Game::Seaquest, &stage1(Game::Seaquest), 1).unwrap();
    let m = snapshot_err(&mut seaquest, &snap);
    assert!(m.contains("the snapshot is of kangaroo, this env plays seaquest"), "{m}");
    let mut other_setup = AtariEnv::new(Game::Kangaroo, &EnvSpec { action_repeat: 2, ..spec.clone() }, 1).unwrap();
    assert!(snapshot_err(&mut other_setup, &snap).contains("other env settings"));
    let mut framed = AtariEnv::new(Game::Kangaroo, &with_frames(Game::Kangaroo), 1).unwrap();
    assert!(snapshot_err(&mut framed, &snap).contains("other env settings"));

    // None of the refusals touched the env.
    assert!(env.snapshot().unwrap() == snap, "a refused restore leaves the env as it was");
}

fn vec_spec() -> EnvSpec {
    stage1(Game::Kangaroo)
}

fn vec_env(game: Game, spec: &EnvSpec, n: usize, seed: u64, workers: &Workers) -> VecEnv {
    let config = groundrl::config::Config::builtin(game.rom()).unwrap();
    VecEnv::new(game, spec, &config.layout, &config.spec.objects, n, seed, workers).unwrap()
}

fn vec_drive(v: &mut VecEnv, steps: usize, seed: u64) -> Vec<Vec<EnvOutput>> {
    let mut rng = SplitMix64::new(seed);
    (0..steps).map(|_| v.step(&(0..v.len()).map(|_| (rng.next_u64() % 18) as usize).collect::<Vec<_>>()).unwrap()).collect()
}

fn vec_round_trip(game: Game, spec: &EnvSpec, before: usize, steps: usize) {
    let exe = std::path::PathBuf::from(env!("CARGO_BIN_EXE_groundrl"));
    let procs = Workers::Processes { count: 2, exe };
    let mut v = vec_env(game, spec, 3, 10, &procs);
    v.reset().unwrap();
    vec_drive(&mut v, before, 1);
    let bytes = v.snapshot().unwrap().to_bytes();
    let want = vec_drive(&mut v, steps, 2);
    let episodes: usize = want.iter().flatten().filter(|o| o.episode.is_some()).count();
    assert!(episodes >= 3, "{game:?}: episodes end (and auto-reset) inside the compared window");
    let snap = VecEnvSnapshot::from_bytes(&bytes).unwrap();
    assert_eq!(snap.len(), 3);
    // Into fresh vector envs of other seeds, in one process and across worker processes.
    for workers in [Workers::InProcess, procs.clone()] {
        let mut fresh = vec_env(game, spec, 3, 99, &workers);
        fresh.restore(&snap).unwrap();
        let got = vec_drive(&mut fresh, steps, 2);
        for (t, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!(g == w, "{game:?} {workers:?}: step {t} after the restore differs");
        }
    }
    // And back into the original.
    v.restore(&snap).unwrap();
    assert!(vec_drive(&mut v, steps, 2) == want, "{game:?}: restoring in place replays the same steps");
}

#[test]
fn kangaroo_vector_env_restore_continues_exactly_across_workers() {
    vec_round_trip(Game::Kangaroo, &stage1(Game::Kangaroo), 13, 30);
}

#[test]
fn seaquest_vector_env_restore_continues_exactly_across_workers_with_frames() {
    vec_round_trip(Game::Seaquest, &with_frames(Game::Seaquest), 5, 24);
}

#[test]
fn bad_vector_env_snapshots_are_refused() {
    let exe = std::path::PathBuf::from(env!("CARGO_BIN_EXE_groundrl"));
    let procs = Workers::Processes { count: 2, exe };
    let spec = vec_spec();
    let mut v = vec_env(Game::Kangaroo, &spec, 2, 0, &procs);
    v.reset().unwrap();
    vec_drive(&mut v, 3, 1);
    let snap = v.snapshot().unwrap();
    let bytes = snap.to_bytes();
    let from = |b: &[u8]| VecEnvSnapshot::from_bytes(b).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(from(b"garbage").contains("not a groundrl vector env snapshot"));
    assert!(from(&bytes[..bytes.len() - 5]).contains("checksum"));
    assert!(from(&bytes[..20]).contains("truncated") || from(&bytes[..20]).contains("not a groundrl"));
    let mut flipped = bytes.clone();
    flipped[bytes.len() / 2] ^= 1;
    assert!(from(&flipped).contains("corrupted"));

    // Another env count, another game, other settings.
    let mut three = vec_env(Game::Kangaroo, &spec, 3, 0, &Workers::InProcess);
    let err = three.restore(&snap).unwrap_err().to_string();
    assert!(err.contains("the snapshot holds 2 envs, this vector env has 3"), "{err}");
    let mut sea = vec_env(Game::Seaquest, &stage1(Game::Seaquest), 2, 0, &procs);
    let err = sea.restore(&snap).unwrap_err().to_string();
    assert!(err.contains("env 0") && err.contains("is of kangaroo"), "{err}");
    // Settings are checked by each env, the worker's included; the workers keep serving.
    let mut other = vec_env(Game::Kangaroo, &EnvSpec { max_episode_steps: Some(21), ..spec.clone() }, 2, 0, &procs);
    other.reset().unwrap();
    let err = other.restore(&snap).unwrap_err().to_string();
    assert!(err.contains("other env settings"), "{err}");
    assert_eq!(other.step(&[0, 0]).unwrap().len(), 2, "the vector env still works after a refused restore");
    assert!(other.snapshot().is_ok());
}
