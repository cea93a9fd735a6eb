//! `groundrl bench env`: environment steps per second with object extraction and game
//! modifications, beside the emulator alone (4 frames per step, no extraction, no
//! modifications) measured in the same run, so the overhead is a ratio.

use std::time::Instant;

use serde::Serialize;

use super::vector::{VecEnv, Workers};
use super::{EnvSpec, RewardMode};
use crate::config::Config;
use crate::emulator::{Emulator, EmulatorSettings};
use crate::error::Result;
use crate::objects::Game;
use crate::rng::SplitMix64;

/// The result of an env benchmark.
#[derive(Debug, Clone, Serialize)]
pub struct EnvBench {
    /// The game.
    pub game: String,
    /// Agent steps timed (over all envs).
    pub steps: u64,
    /// Number of envs.
    pub envs: usize,
    /// Worker processes (0: in process).
    pub workers: usize,
    /// The modifications active while timing.
    pub modifications: Vec<String>,
    /// Whether the neural observation (84×84×4 frames) was produced.
    pub frames: bool,
    /// Agent steps per second with extraction and modifications.
    pub steps_per_sec: f64,
    /// Agent steps per second of the bare emulator in this process (4 frames per step).
    pub raw_steps_per_sec: f64,
    /// steps_per_sec / raw_steps_per_sec.
    pub ratio: f64,
    /// With K > 1: the same envs all in one process, measured in the same run.
    pub one_process_steps_per_sec: Option<f64>,
    /// steps_per_sec / one_process_steps_per_sec.
    pub scaling: Option<f64>,
}

/// The stage-1 modifications of the thesis for a game (Section 5.1.3).
pub fn stage1_modifications(game: Game) -> Vec<String> {
    let names: &[&str] = match game {
        Game::Kangaroo => &["disable_monkeys", "disable_coconut", "disable_thrown_coconut", "change_level_0", "randomize_kangaroo_position"],
        Game::Seaquest => &["disable_enemies"],
    };
    names.iter().map(|s| s.to_string()).collect()
}

/// Times `steps` agent steps of `envs` envs (random actions) on `workers` (with the neural
/// observation when `frames`), the bare emulator for the same number of steps, and, when there
/// are several workers, the same envs on one worker. The measurements are interleaved in ten
/// chunks (A, B, C, A, B, C, …) so that a noisy machine affects all of them alike.
pub fn run(game: Game, steps: u64, envs: usize, workers: &Workers, frames: bool) -> Result<EnvBench> {
    let config = Config::builtin(game.rom())?;
    let modifications = stage1_modifications(game);
    let spec = EnvSpec {
        modifications: modifications.clone(),
        reward: RewardMode::Shaped { goal: 1.0, points: 0.0 },
        frames: frames.then(super::frames::FrameSpec::default),
        ..Default::default()
    };
    let mut rng = SplitMix64::new(1);
    let mut venv = VecEnv::new(game, &spec, &config.layout, &config.spec.objects, envs, 0, workers)?;
    venv.reset()?;
    let mut single = match workers {
        Workers::Processes { count, exe } if *count > 1 => {
            let one = Workers::Processes { count: 1, exe: exe.clone() };
            let mut v = VecEnv::new(game, &spec, &config.layout, &config.spec.objects, envs, 0, &one)?;
            v.reset()?;
            Some(v)
        }
        _ => None,
    };
    let mut emu = Emulator::new(game.rom(), &EmulatorSettings::default(), 0)?;
    let chunks = 10u64;
    let rounds = steps.div_ceil(envs as u64 * chunks).max(1);
    let timed = rounds * chunks * envs as u64;
    let (mut t_env, mut t_single, mut t_raw) = (0f64, 0f64, 0f64);
    let vector_rounds = |v: &mut VecEnv, rng: &mut SplitMix64| -> Result<f64> {
        let t = Instant::now();
        for _ in 0..rounds {
            let actions: Vec<usize> = (0..envs).map(|_| (rng.next_u64() % 18) as usize).collect();
            v.step(&actions)?;
        }
        Ok(t.elapsed().as_secs_f64())
    };
    for _ in 0..chunks {
        t_env += vector_rounds(&mut venv, &mut rng)?;
        if let Some(v) = single.as_mut() {
            t_single += vector_rounds(v, &mut rng)?;
        }
        let t = Instant::now();
        for _ in 0..rounds * envs as u64 {
            let a = (rng.next_u64() % 18) as usize;
            if emu.frames(a, 4, &[], &[], false)?.game_over {
                emu.reset(None)?;
            }
        }
        t_raw += t.elapsed().as_secs_f64();
    }
    let steps_per_sec = timed as f64 / t_env;
    let raw_steps_per_sec = timed as f64 / t_raw;
    let one_process_steps_per_sec = single.is_some().then(|| timed as f64 / t_single);
    let workers = match workers {
        Workers::InProcess => 0,
        Workers::Processes { count, .. } => *count,
    };
    Ok(EnvBench {
        game: game.rom().into(),
        steps: timed,
        envs,
        workers,
        modifications,
        frames,
        steps_per_sec,
        raw_steps_per_sec,
        ratio: steps_per_sec / raw_steps_per_sec,
        one_process_steps_per_sec,
        scaling: one_process_steps_per_sec.map(|one| steps_per_sec / one),
    })
}
