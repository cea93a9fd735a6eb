//! The Atari environments of the thesis (Sections 5.1.3, 5.1.4): the real Kangaroo and Seaquest
//! ROMs through the emulator bridge, objects from RAM as OCAtari reports them, HackAtari's game
//! modifications, and the stage settings: goal-only or shaped reward, episode cap, agent-level
//! action repeat and a goals counter.
//!
//! One env step is HackAtari's loop (reference/atari-objects.md §5.1): for each of `frameskip`
//! frames, apply all modifications, then emulate; if an early frame ends the game the remaining
//! early frames are skipped and the final frame still runs; then one object detection.

pub mod bench;
pub mod frames;
pub mod modifications;
pub mod vector;

use serde::{Deserialize, Serialize};

use crate::emulator::{Emulator, EmulatorSettings};
use crate::error::{Error, Result};
use crate::objects::{Detector, Game, GameObject};
use crate::rng::SplitMix64;
use modifications::Modification;

/// How rewards are given (Section 5.1.3).
///
/// In YAML: `reward: game` or `reward: { shaped: { goal: 20, points: 1 } }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawReward", into = "RawReward")]
pub enum RewardMode {
    /// The game's score difference.
    Game,
    /// `goal` for reaching the level's goal, `points` for a step with any other in-game points.
    /// Stage 1: goal 1, points 0 (goal-only); stage 2: goal 20, points 1.
    Shaped {
        /// Reward for a goal.
        goal: f64,
        /// Reward for a step with other in-game points.
        points: f64,
    },
}

/// The YAML forms of [`RewardMode`].
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
enum RawReward {
    Name(String),
    Shaped { shaped: ShapedReward },
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ShapedReward {
    goal: f64,
    points: f64,
}

impl TryFrom<RawReward> for RewardMode {
    type Error = String;
    fn try_from(raw: RawReward) -> std::result::Result<Self, String> {
        match raw {
            RawReward::Name(n) if n == "game" => Ok(RewardMode::Game),
            RawReward::Name(n) => Err(format!("unknown reward '{n}'; expected game or {{shaped: {{goal: G, points: P}}}}")),
            RawReward::Shaped { shaped } => Ok(RewardMode::Shaped { goal: shaped.goal, points: shaped.points }),
        }
    }
}

impl From<RewardMode> for RawReward {
    fn from(r: RewardMode) -> RawReward {
        match r {
            RewardMode::Game => RawReward::Name("game".into()),
            RewardMode::Shaped { goal, points } => RawReward::Shaped { shaped: ShapedReward { goal, points } },
        }
    }
}

/// Settings of one environment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvSpec {
    /// Emulated frames per env step (ALE v5: 4).
    #[serde(default = "default_frameskip")]
    pub frameskip: u32,
    /// Sticky-action probability, applied per frame (ALE v5: 0.25).
    #[serde(default = "default_sticky")]
    pub repeat_action_probability: f64,
    /// ALE's frame cap per episode (ALE v5: 108 000).
    #[serde(default = "default_max_frames")]
    pub max_frames: u32,
    /// HackAtari modification names.
    #[serde(default)]
    pub modifications: Vec<String>,
    /// Reward mode.
    #[serde(default = "default_reward")]
    pub reward: RewardMode,
    /// Episode cap in agent steps (stage 1: 3000), `None` for none.
    #[serde(default)]
    pub max_episode_steps: Option<u32>,
    /// Agent-level action repeat: each agent action is held for this many env steps (stage 1: 4).
    #[serde(default = "default_repeat")]
    pub action_repeat: u32,
    /// Include OCAtari's HUD slots in the object list.
    #[serde(default)]
    pub hud: bool,
    /// The neural observation (None: no frames are produced, as in stage 1).
    #[serde(default)]
    pub frames: Option<frames::FrameSpec>,
    /// BlendRL's NoopReset: 1 to `noop_max` random no-op steps after a reset (0: off; BlendRL 30).
    #[serde(default)]
    pub noop_max: u32,
    /// BlendRL's FireReset: FIRE then UP after a reset.
    #[serde(default)]
    pub fire_reset: bool,
    /// BlendRL's EpisodicLife: a lost life ends the episode for the learner, the game goes on.
    #[serde(default)]
    pub episodic_life: bool,
    /// BlendRL's ClipReward: the game reward becomes its sign (reward mode `game` only).
    #[serde(default)]
    pub clip_reward: bool,
}

fn default_frameskip() -> u32 {
    4
}
fn default_sticky() -> f64 {
    0.25
}
fn default_max_frames() -> u32 {
    108_000
}
fn default_reward() -> RewardMode {
    RewardMode::Game
}
fn default_repeat() -> u32 {
    1
}

impl Default for EnvSpec {
    fn default() -> Self {
        EnvSpec {
            frameskip: default_frameskip(),
            repeat_action_probability: default_sticky(),
            max_frames: default_max_frames(),
            modifications: Vec::new(),
            reward: default_reward(),
            max_episode_steps: None,
            action_repeat: default_repeat(),
            hud: false,
            frames: None,
            noop_max: 0,
            fire_reset: false,
            episodic_life: false,
            clip_reward: false,
        }
    }
}

/// What one agent step returns.
#[derive(Debug, Clone, PartialEq)]
pub struct StepResult {
    /// The reward under the reward mode.
    pub reward: f64,
    /// The game's own score difference over the step.
    pub game_reward: i32,
    /// The game is over.
    pub terminated: bool,
    /// The episode was cut (ALE's frame cap or the episode cap).
    pub truncated: bool,
    /// Goals reached in this step.
    pub goals: u32,
    /// Goals reached so far in the episode (the step info's goals counter).
    pub episode_goals: u32,
    /// Seaquest: divers picked up in this step; 0 in Kangaroo.
    pub divers: u32,
    /// The game itself is over (with `episodic_life`, `terminated` also marks a lost life).
    pub game_over: bool,
}

/// What one env step (frameskip frames and a detection) gives.
struct EnvStep {
    reward: i32,
    goal: bool,
    divers: u32,
    game_over: bool,
    truncated: bool,
    lives: i32,
}

/// The first bytes of an env snapshot; the version is part of it.
const SNAPSHOT_MAGIC: &[u8] = b"groundrl-env-snapshot/1 ";

/// The Rust-side state of an env in a snapshot (the emulator's state follows it as bytes).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SavedEnv {
    spec: EnvSpec,
    /// The modifications in effect (their debug form: they carry no state of their own).
    mods: String,
    rng: u64,
    ram: Vec<u8>,
    episode_start: bool,
    episode_steps: u32,
    episode_goals: u32,
    seeded: bool,
    stack: Option<Vec<Vec<u8>>>,
    lives: i32,
    game_over: bool,
    detector: serde_json::Value,
}

/// A snapshot checked and split: the Rust-side state and the emulator's bytes.
struct ParsedSnapshot<'a> {
    saved: SavedEnv,
    emulator: &'a [u8],
}

/// SHA-256 of `bytes` (the checksum of snapshots).
pub(crate) fn digest(bytes: &[u8]) -> [u8; 32] {
    use sha2::Digest;
    sha2::Sha256::digest(bytes).into()
}

/// Takes `n` bytes off the front of `rest`, or says what is missing.
fn take<'a>(rest: &mut &'a [u8], n: usize, what: &str) -> Result<&'a [u8]> {
    if rest.len() < n {
        return Err(Error::Snapshot(format!("truncated: {what} needs {n} bytes, {} left", rest.len())));
    }
    let (head, tail) = rest.split_at(n);
    *rest = tail;
    Ok(head)
}

/// Reads a little-endian u64 length off the front of `rest`.
fn take_len(rest: &mut &[u8], what: &str) -> Result<usize> {
    let b = take(rest, 8, what)?;
    let n = u64::from_le_bytes(b.try_into().map_err(|_| Error::Snapshot(format!("truncated {what}")))?);
    usize::try_from(n).map_err(|_| Error::Snapshot(format!("{what} of {n} bytes is impossible")))
}

/// Checks an env snapshot of `game` (format, version, game, checksum) and splits it.
///
/// Layout: `SNAPSHOT_MAGIC`, the game's name, `\n`, the length (u64 LE) and JSON of
/// [`SavedEnv`], the length and bytes of the emulator's state, and the SHA-256 of all before.
fn parse_snapshot(game: Game, bytes: &[u8]) -> Result<ParsedSnapshot<'_>> {
    if !bytes.starts_with(SNAPSHOT_MAGIC) {
        let looks = bytes.starts_with(b"groundrl-env-snapshot/");
        return Err(Error::Snapshot(if looks {
            let end = bytes.iter().position(|b| *b == b' ').unwrap_or(bytes.len()).min(40);
            format!("unsupported version '{}' (this build reads {})", String::from_utf8_lossy(&bytes[..end]), String::from_utf8_lossy(SNAPSHOT_MAGIC).trim_end())
        } else {
            "not a groundrl env snapshot".to_string()
        }));
    }
    if bytes.len() < SNAPSHOT_MAGIC.len() + 32 {
        return Err(Error::Snapshot(format!("truncated ({} bytes)", bytes.len())));
    }
    let (body, sum) = bytes.split_at(bytes.len() - 32);
    if digest(body) != sum {
        return Err(Error::Snapshot(format!("corrupted or truncated ({} bytes; the checksum does not match)", bytes.len())));
    }
    let mut rest = &body[SNAPSHOT_MAGIC.len()..];
    let name_end = rest.iter().take(64).position(|b| *b == b'\n').ok_or_else(|| Error::Snapshot("truncated: no game name".into()))?;
    let name = String::from_utf8_lossy(&rest[..name_end]).into_owned();
    if name != game.rom() {
        return Err(Error::Snapshot(format!("the snapshot is of {name}, this env plays {}", game.rom())));
    }
    rest = &rest[name_end + 1..];
    let n = take_len(&mut rest, "the env state's length")?;
    let json = take(&mut rest, n, "the env state")?;
    let saved: SavedEnv = serde_json::from_slice(json).map_err(|e| Error::Snapshot(format!("malformed env state: {e}")))?;
    let n = take_len(&mut rest, "the emulator state's length")?;
    let emulator = take(&mut rest, n, "the emulator state")?;
    if !rest.is_empty() {
        return Err(Error::Snapshot(format!("{} unexpected bytes after the emulator state", rest.len())));
    }
    if saved.ram.len() != 128 {
        return Err(Error::Snapshot(format!("the saved RAM has {} bytes, expected 128", saved.ram.len())));
    }
    Ok(ParsedSnapshot { saved, emulator })
}

/// Checks that `bytes` is an intact env snapshot of `game` (format, version, game, checksum),
/// without an env to restore it into; [`AtariEnv::restore`] also checks that it fits the env.
pub fn check_snapshot(game: Game, bytes: &[u8]) -> Result<()> {
    parse_snapshot(game, bytes).map(|_| ())
}

/// One real Atari environment.
pub struct AtariEnv {
    game: Game,
    spec: EnvSpec,
    emu: Emulator,
    detector: Box<dyn Detector>,
    mods: Vec<Modification>,
    rng: SplitMix64,
    ram: [u8; 128],
    episode_start: bool,
    episode_steps: u32,
    episode_goals: u32,
    seeded: bool,
    stack: Option<frames::FrameStack>,
    lives: i32,
    game_over: bool,
}

impl std::fmt::Debug for AtariEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AtariEnv").field("game", &self.game).field("spec", &self.spec).finish()
    }
}

impl AtariEnv {
    /// An environment for `game`, seeded with `seed` (the emulator is seeded as gymnasium's
    /// `reset(seed)`; later resets continue its random streams).
    pub fn new(game: Game, spec: &EnvSpec, seed: u64) -> Result<AtariEnv> {
        let mods = modifications::parse(game, &spec.modifications)?;
        if spec.frameskip == 0 || spec.action_repeat == 0 {
            return Err(crate::Error::Invalid("frameskip and action_repeat must be at least 1".into()));
        }
        let settings = EmulatorSettings { repeat_action_probability: spec.repeat_action_probability, max_frames: spec.max_frames, ..Default::default() };
        let emu = Emulator::new(game.rom(), &settings, seed)?;
        Ok(AtariEnv {
            game,
            spec: spec.clone(),
            emu,
            detector: game.detector(spec.hud),
            mods,
            rng: SplitMix64::new(seed ^ 0x005E_ED0F_A7A2),
            ram: [0; 128],
            episode_start: true,
            episode_steps: 0,
            episode_goals: 0,
            seeded: true,
            stack: spec.frames.as_ref().map(frames::FrameStack::new),
            lives: 0,
            game_over: true,
        })
    }

    /// Builds an env with modifications given directly (e.g. HackAtari-exact variants).
    pub fn with_modifications(game: Game, spec: &EnvSpec, seed: u64, mods: Vec<Modification>) -> Result<AtariEnv> {
        let mut env = Self::new(game, &EnvSpec { modifications: Vec::new(), ..spec.clone() }, seed)?;
        env.mods = mods;
        Ok(env)
    }

    /// Starts a new episode: resets the game (the first reset after construction keeps the
    /// seeded state) and re-creates the object list; then BlendRL's reset wrappers, when on:
    /// with `episodic_life` after a lost life only a no-op step (the game goes on), random
    /// no-ops, FIRE and UP.
    pub fn reset(&mut self) -> Result<&[Option<GameObject>]> {
        if self.spec.episodic_life && !self.game_over {
            self.env_step(0)?;
        } else {
            self.hard_reset()?;
            if self.spec.noop_max > 0 {
                let n = 1 + self.rng.next_u64() % u64::from(self.spec.noop_max);
                for _ in 0..n {
                    if self.env_step(0)?.game_over {
                        self.hard_reset()?;
                    }
                }
            }
        }
        if self.spec.fire_reset {
            for action in [1, 2] {
                if self.env_step(action)?.game_over {
                    self.hard_reset()?;
                }
            }
        }
        self.lives = self.emu.lives()?;
        self.game_over = false;
        self.episode_start = true;
        self.episode_steps = 0;
        self.episode_goals = 0;
        Ok(self.detector.slots())
    }

    fn hard_reset(&mut self) -> Result<()> {
        if self.seeded {
            self.seeded = false;
        } else {
            self.emu.reset(None)?;
        }
        self.ram = self.emu.ram()?;
        self.detector.reset(&self.ram);
        if let Some(stack) = &mut self.stack {
            let screen = self.emu.screen_rgb()?;
            stack.reset(stack.observe(&screen, None));
        }
        Ok(())
    }

    /// Re-seeds the emulator and resets (gymnasium's `reset(seed=s)`).
    pub fn reset_with_seed(&mut self, seed: u64) -> Result<&[Option<GameObject>]> {
        self.emu.reset(Some(seed))?;
        self.seeded = true;
        self.reset()
    }

    /// One agent step with ALE action `action` (held for `action_repeat` env steps).
    pub fn step(&mut self, action: usize) -> Result<StepResult> {
        let mut out = StepResult { reward: 0.0, game_reward: 0, terminated: false, truncated: false, goals: 0, episode_goals: 0, divers: 0, game_over: false };
        for _ in 0..self.spec.action_repeat {
            let step = self.env_step(action)?;
            let (game_reward, goal) = (step.reward, step.goal);
            out.game_reward += game_reward;
            out.goals += u32::from(goal);
            out.divers += step.divers;
            out.reward += match self.spec.reward {
                RewardMode::Game if self.spec.clip_reward => f64::from(game_reward.signum()),
                RewardMode::Game => game_reward as f64,
                RewardMode::Shaped { goal: g, points } => {
                    if goal {
                        g
                    } else if game_reward > 0 && self.points_count() {
                        points
                    } else {
                        0.0
                    }
                }
            };
            out.game_over = step.game_over;
            out.terminated = out.game_over;
            out.truncated = step.truncated;
            if self.spec.episodic_life {
                if step.lives < self.lives && step.lives > 0 {
                    out.terminated = true;
                }
                self.lives = step.lives;
            }
            if out.terminated || out.truncated {
                break;
            }
        }
        self.game_over = out.game_over || out.truncated;
        self.episode_steps += 1;
        self.episode_goals += out.goals;
        if let Some(cap) = self.spec.max_episode_steps {
            if self.episode_steps >= cap && !out.terminated {
                out.truncated = true;
                self.game_over = true;
            }
        }
        out.episode_goals = self.episode_goals;
        Ok(out)
    }

    /// HackAtari's step: modifications before every frame, then one detection; all frames of
    /// the step run in one call to the emulator.
    fn env_step(&mut self, action: usize) -> Result<EnvStep> {
        let prev = self.ram;
        let first = self.frame_writes();
        let later = self.frame_writes();
        let f = self.emu.frames(action, self.spec.frameskip, &first, &later, self.stack.is_some())?;
        self.ram = f.ram;
        self.push_observation(&f.screens);
        self.detector.detect(&self.ram);
        Ok(EnvStep { reward: f.reward, goal: self.goal_reached(&prev), divers: self.divers_collected(&prev), game_over: f.game_over, truncated: f.truncated, lives: f.lives })
    }

    /// Pushes the observation of a step's last two screens (oldest first) onto the stack.
    fn push_observation(&mut self, screens: &[Vec<u8>]) {
        if let (Some(stack), Some(last)) = (&mut self.stack, screens.last()) {
            let before = if screens.len() > 1 { screens.first().map(Vec::as_slice) } else { None };
            let obs = stack.observe(last, before);
            stack.push(obs);
        }
    }

    /// The writes of all modifications before one frame (the first frame of an episode also
    /// places the kangaroo).
    fn frame_writes(&mut self) -> Vec<modifications::Write> {
        let start = self.episode_start;
        let coin = start && self.mods.iter().any(Modification::is_episode_start) && self.rng.coin();
        let mut writes = Vec::new();
        for m in &self.mods {
            m.writes(start, coin, &mut writes);
        }
        self.episode_start = false;
        writes
    }

    /// Goal detectors (reference/atari-objects.md §7): Kangaroo, the player's row becomes 0 (the
    /// child is reached); Seaquest, the sub surfaces (depth byte 13 after > 13) with six divers.
    fn goal_reached(&self, prev: &[u8; 128]) -> bool {
        match self.game {
            Game::Kangaroo => self.ram[16] == 0 && prev[16] != 0,
            Game::Seaquest => self.ram[97] == 13 && prev[97] > 13 && self.ram[62] == 6,
        }
    }

    /// Seaquest: divers picked up since `prev` (the collected-divers count, RAM[62], goes up).
    fn divers_collected(&self, prev: &[u8; 128]) -> u32 {
        match self.game {
            Game::Kangaroo => 0,
            Game::Seaquest => u32::from(self.ram[62].saturating_sub(prev[62]).min(6)),
        }
    }

    /// Whether in-game points count as "other points" now: not while the level bonus of a reached
    /// goal is paid (Kangaroo: player on the top row; Seaquest: at the surface, where the rescue
    /// tally is paid).
    fn points_count(&self) -> bool {
        match self.game {
            Game::Kangaroo => self.ram[16] != 0,
            Game::Seaquest => self.ram[97] > 13,
        }
    }

    /// The env's complete state: the emulator's (its random generator, frame counter and last
    /// action included) and every Rust-side part (episode counters, lives, the seeded flag, the
    /// random generator of resets and modifications, the RAM copy, the frame stack and the
    /// object detector's history). A fresh env of the same game and settings, whatever its
    /// seed, continues exactly as this one after [`AtariEnv::restore`].
    ///
    /// The format starts with a version tag and the game's name and ends with a SHA-256 checksum.
    pub fn snapshot(&self) -> Result<Vec<u8>> {
        let saved = SavedEnv {
            spec: self.spec.clone(),
            mods: format!("{:?}", self.mods),
            rng: self.rng.state(),
            ram: self.ram.to_vec(),
            episode_start: self.episode_start,
            episode_steps: self.episode_steps,
            episode_goals: self.episode_goals,
            seeded: self.seeded,
            stack: self.stack.as_ref().map(frames::FrameStack::observations),
            lives: self.lives,
            game_over: self.game_over,
            detector: self.detector.save(),
        };
        let json = serde_json::to_vec(&saved).map_err(|e| Error::Snapshot(format!("cannot encode the env state: {e}")))?;
        let emulator = self.emu.snapshot()?;
        let mut out = Vec::with_capacity(SNAPSHOT_MAGIC.len() + 16 + json.len() + emulator.len() + 64);
        out.extend_from_slice(SNAPSHOT_MAGIC);
        out.extend_from_slice(self.game.rom().as_bytes());
        out.push(b'\n');
        out.extend_from_slice(&(json.len() as u64).to_le_bytes());
        out.extend_from_slice(&json);
        out.extend_from_slice(&(emulator.len() as u64).to_le_bytes());
        out.extend_from_slice(&emulator);
        let sum = digest(&out);
        out.extend_from_slice(&sum);
        Ok(out)
    }

    /// Restores a snapshot of [`AtariEnv::snapshot`]. A snapshot of another game, of an env with
    /// other settings or modifications, or a corrupted or truncated one is refused with an
    /// [`Error::Snapshot`] saying why, and the env is left unchanged.
    pub fn restore(&mut self, bytes: &[u8]) -> Result<()> {
        let ParsedSnapshot { saved, emulator } = parse_snapshot(self.game, bytes)?;
        if saved.spec != self.spec {
            return Err(Error::Snapshot(format!("the snapshot was taken with other env settings ({:?}; this env: {:?})", saved.spec, self.spec)));
        }
        let mods = format!("{:?}", self.mods);
        if saved.mods != mods {
            return Err(Error::Snapshot(format!("the snapshot was taken with modifications {}, this env has {mods}", saved.mods)));
        }
        let mut stack = self.stack.clone();
        match (&mut stack, saved.stack) {
            (Some(stack), Some(obs)) => stack.set_observations(obs).map_err(Error::Snapshot)?,
            (None, None) => {}
            _ => return Err(Error::Snapshot("the snapshot's frame stack does not fit the env's frame settings".into())),
        }
        let mut detector = self.game.detector(self.spec.hud);
        detector.load(&saved.detector)?;
        let mut ram = [0u8; 128];
        ram.copy_from_slice(&saved.ram);
        // The emulator last: it is the only part that can fail after the checks.
        self.emu.restore(emulator)?;
        self.detector = detector;
        self.stack = stack;
        self.rng = SplitMix64::new(saved.rng);
        self.ram = ram;
        self.episode_start = saved.episode_start;
        self.episode_steps = saved.episode_steps;
        self.episode_goals = saved.episode_goals;
        self.seeded = saved.seeded;
        self.lives = saved.lives;
        self.game_over = saved.game_over;
        Ok(())
    }

    /// The current object slots (OCAtari's order).
    pub fn objects(&self) -> &[Option<GameObject>] {
        self.detector.slots()
    }

    /// The stacked neural observation [stack, size, size] (None when frames are off).
    pub fn observation(&self) -> Option<Vec<u8>> {
        self.stack.as_ref().map(frames::FrameStack::stacked)
    }

    /// The RAM after the last step.
    pub fn ram(&self) -> &[u8; 128] {
        &self.ram
    }

    /// The game.
    pub fn game(&self) -> Game {
        self.game
    }

    /// The emulator, for screens.
    pub fn emulator(&self) -> &Emulator {
        &self.emu
    }
}

