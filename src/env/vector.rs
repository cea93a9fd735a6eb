//! Vectorised environments with auto-reset (Section 5.1.2: N envs stepped together). The GIL
//! serialises emulation inside one process, so the envs can run in K processes: this one and
//! K − 1 workers (the same binary started as `groundrl __env-worker`), talking a small binary
//! protocol over pipes. A worker that dies is reported with its error output; the trainer never
//! hangs on it.

use std::io::{BufReader, BufWriter, Read, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};

use super::{AtariEnv, EnvSpec};
use crate::error::{Error, Result};
use crate::layout::{CategorySpec, ObjectLayout};
use crate::objects::{state_rows, Game};

/// Statistics of a finished episode.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeStats {
    /// Sum of rewards under the reward mode.
    pub reward: f64,
    /// Sum of the game's score differences.
    pub game_return: f64,
    /// Agent steps.
    pub length: u32,
    /// Goals reached.
    pub goals: u32,
    /// Seaquest: divers picked up (what Table 5.4 counts as Seaquest's goals); 0 in Kangaroo.
    pub divers: u32,
}

/// One env's result of a vector step.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvOutput {
    /// The object-centric state [E·4] after the step (after an auto-reset: the new episode's first).
    pub state: Vec<f32>,
    /// Reward of the step.
    pub reward: f32,
    /// The game ended in this step.
    pub terminated: bool,
    /// The episode was cut in this step.
    pub truncated: bool,
    /// Goals reached in this step.
    pub goals: u32,
    /// The finished episode's statistics, when the step ended the game (or cut it); with
    /// episodic life, the lives of one game form one episode here.
    pub episode: Option<EpisodeStats>,
    /// The stacked neural observation [stack, size, size], when frames are on.
    pub frames: Option<Vec<u8>>,
}

/// Where the envs run.
#[derive(Debug, Clone, PartialEq)]
pub enum Workers {
    /// All envs in this process, stepped one after another.
    InProcess,
    /// The envs split into `count` shares stepped in parallel: one in this process, the others
    /// in `count − 1` worker processes running `exe __env-worker` (so that on K CPUs, K
    /// processes step envs and none only waits).
    Processes {
        /// Number of processes stepping envs, this one included.
        count: usize,
        /// The groundrl binary.
        exe: PathBuf,
    },
}

/// A snapshot of a vector env: the complete state of every env (see [`AtariEnv::snapshot`]) and
/// its running episode statistics, in env order. [`VecEnv::restore`] on a vector env of the same
/// game, settings and size continues exactly; [`VecEnvSnapshot::to_bytes`] gives the form a
/// checkpoint file stores.
#[derive(Debug, Clone, PartialEq)]
pub struct VecEnvSnapshot {
    envs: Vec<SlotSnapshot>,
}

/// One env of a [`VecEnvSnapshot`].
#[derive(Debug, Clone, PartialEq)]
struct SlotSnapshot {
    stats: EpisodeStats,
    env: Vec<u8>,
}

/// The first bytes of a serialised vector env snapshot; the version is part of it.
const VEC_SNAPSHOT_MAGIC: &[u8] = b"groundrl-vecenv-snapshot/2\n";

/// Bytes of encoded episode statistics.
const STATS_LEN: usize = 8 + 8 + 4 + 4 + 4;

/// The most bytes one env snapshot may have (a guard against corrupted lengths).
const MAX_ENV_SNAPSHOT: usize = 1 << 28;

fn encode_stats(e: &EpisodeStats) -> [u8; STATS_LEN] {
    let mut b = [0u8; STATS_LEN];
    b[0..8].copy_from_slice(&e.reward.to_le_bytes());
    b[8..16].copy_from_slice(&e.game_return.to_le_bytes());
    b[16..20].copy_from_slice(&e.length.to_le_bytes());
    b[20..24].copy_from_slice(&e.goals.to_le_bytes());
    b[24..28].copy_from_slice(&e.divers.to_le_bytes());
    b
}

fn decode_stats(b: &[u8; STATS_LEN]) -> EpisodeStats {
    let f64_at = |i: usize| f64::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3], b[i + 4], b[i + 5], b[i + 6], b[i + 7]]);
    let u32_at = |i: usize| u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    EpisodeStats { reward: f64_at(0), game_return: f64_at(8), length: u32_at(16), goals: u32_at(20), divers: u32_at(24) }
}

impl VecEnvSnapshot {
    /// Number of envs in the snapshot.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Whether the snapshot holds no env (never for one of [`VecEnv::snapshot`]).
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The snapshot as bytes: a version tag, the env count (u64 LE), per env its episode
    /// statistics, length (u64 LE) and env snapshot, then a SHA-256 checksum of all before.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = VEC_SNAPSHOT_MAGIC.to_vec();
        out.extend_from_slice(&(self.envs.len() as u64).to_le_bytes());
        for s in &self.envs {
            out.extend_from_slice(&encode_stats(&s.stats));
            out.extend_from_slice(&(s.env.len() as u64).to_le_bytes());
            out.extend_from_slice(&s.env);
        }
        let sum = super::digest(&out);
        out.extend_from_slice(&sum);
        out
    }

    /// Reads the bytes of [`VecEnvSnapshot::to_bytes`]; anything else (another format or
    /// version, a truncated or corrupted snapshot) is an [`Error::Snapshot`] saying so.
    pub fn from_bytes(bytes: &[u8]) -> Result<VecEnvSnapshot> {
        if !bytes.starts_with(VEC_SNAPSHOT_MAGIC) {
            let msg = if bytes.starts_with(b"groundrl-vecenv-snapshot/") {
                "a vector env snapshot of an unsupported version (this build reads version 1)"
            } else {
                "not a groundrl vector env snapshot"
            };
            return Err(Error::Snapshot(msg.into()));
        }
        if bytes.len() < VEC_SNAPSHOT_MAGIC.len() + 8 + 32 {
            return Err(Error::Snapshot(format!("truncated vector env snapshot ({} bytes)", bytes.len())));
        }
        let (body, sum) = bytes.split_at(bytes.len() - 32);
        let want = super::digest(body);
        if want != sum {
            return Err(Error::Snapshot(format!("vector env snapshot corrupted or truncated ({} bytes; the checksum does not match)", bytes.len())));
        }
        let mut rest = &body[VEC_SNAPSHOT_MAGIC.len()..];
        let mut take = |n: usize, what: &str| -> Result<&[u8]> {
            if rest.len() < n {
                return Err(Error::Snapshot(format!("truncated vector env snapshot: {what} needs {n} bytes, {} left", rest.len())));
            }
            let (head, tail) = rest.split_at(n);
            rest = tail;
            Ok(head)
        };
        let len = |b: &[u8]| -> Result<usize> {
            let n = u64::from_le_bytes(b.try_into().map_err(|_| Error::Snapshot("truncated length".into()))?);
            usize::try_from(n).map_err(|_| Error::Snapshot(format!("impossible length {n}")))
        };
        let count = len(take(8, "the env count")?)?;
        let mut envs = Vec::new();
        for i in 0..count {
            let stats: &[u8; STATS_LEN] = take(STATS_LEN, "episode statistics")?.try_into().map_err(|_| Error::Snapshot("truncated statistics".into()))?;
            let stats = decode_stats(stats);
            let n = len(take(8, "an env snapshot's length")?)?;
            let env = take(n, &format!("env {i}'s snapshot"))?.to_vec();
            envs.push(SlotSnapshot { stats, env });
        }
        if !rest.is_empty() {
            return Err(Error::Snapshot(format!("{} unexpected bytes after the last env of the vector env snapshot", rest.len())));
        }
        if envs.is_empty() {
            return Err(Error::Snapshot("the vector env snapshot holds no env".into()));
        }
        Ok(VecEnvSnapshot { envs })
    }
}

/// The settings a worker needs, sent as its first line.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct WorkerInit {
    game: Game,
    spec: EnvSpec,
    objects: Vec<CategorySpec>,
    seeds: Vec<u64>,
}

/// An env with its running episode statistics.
struct Slot {
    env: AtariEnv,
    stats: EpisodeStats,
}

fn zero_stats() -> EpisodeStats {
    EpisodeStats { reward: 0.0, game_return: 0.0, length: 0, goals: 0, divers: 0 }
}

struct Local {
    slots: Vec<Slot>,
    layout: ObjectLayout,
}

impl Local {
    fn new(init: &WorkerInit) -> Result<Local> {
        let layout = ObjectLayout::new(&init.objects).map_err(Error::Invalid)?;
        let slots = init
            .seeds
            .iter()
            .map(|&s| Ok(Slot { env: AtariEnv::new(init.game, &init.spec, s)?, stats: zero_stats() }))
            .collect::<Result<_>>()?;
        Ok(Local { slots, layout })
    }

    fn reset(&mut self) -> Result<Vec<EnvOutput>> {
        let layout = &self.layout;
        self.slots
            .iter_mut()
            .map(|s| {
                s.stats = zero_stats();
                let state = state_rows(s.env.reset()?, layout);
                Ok(EnvOutput { state, reward: 0.0, terminated: false, truncated: false, goals: 0, episode: None, frames: s.env.observation() })
            })
            .collect()
    }

    fn snapshot(&self) -> Result<Vec<SlotSnapshot>> {
        self.slots.iter().map(|s| Ok(SlotSnapshot { stats: s.stats.clone(), env: s.env.snapshot()? })).collect()
    }

    /// Restores every env (one snapshot each, in order); on an error the envs before it are
    /// restored, the others unchanged.
    fn restore(&mut self, snaps: &[SlotSnapshot]) -> Result<()> {
        if snaps.len() != self.slots.len() {
            return Err(Error::Snapshot(format!("{} env snapshots for {} envs", snaps.len(), self.slots.len())));
        }
        for (slot, snap) in self.slots.iter_mut().zip(snaps) {
            slot.env.restore(&snap.env)?;
            slot.stats = snap.stats.clone();
        }
        Ok(())
    }

    fn step(&mut self, actions: &[usize]) -> Result<Vec<EnvOutput>> {
        let layout = &self.layout;
        self.slots
            .iter_mut()
            .zip(actions)
            .map(|(s, &a)| {
                let r = s.env.step(a)?;
                s.stats.reward += r.reward;
                s.stats.game_return += r.game_reward as f64;
                s.stats.length += 1;
                s.stats.goals += r.goals;
                s.stats.divers += r.divers;
                let done = r.terminated || r.truncated;
                let finished = r.game_over || r.truncated;
                let episode = finished.then(|| std::mem::replace(&mut s.stats, zero_stats()));
                let state = if done { state_rows(s.env.reset()?, layout) } else { state_rows(s.env.objects(), layout) };
                Ok(EnvOutput { state, reward: r.reward as f32, terminated: r.terminated, truncated: r.truncated, goals: r.goals, episode, frames: s.env.observation() })
            })
            .collect()
    }
}

struct Worker {
    child: Child,
    stdin: BufWriter<ChildStdin>,
    stdout: BufReader<ChildStdout>,
    stderr: Arc<Mutex<String>>,
    envs: std::ops::Range<usize>,
}

/// N environments stepped together, with auto-reset. The first share of the envs runs in this
/// process, the other shares in worker processes; all shares step at the same time.
pub struct VecEnv {
    game: Game,
    local: Local,
    workers: Vec<Worker>,
    n: usize,
    rows: usize,
    frame_len: usize,
}

const OP_RESET: u8 = 1;
const OP_STEP: u8 = 2;
/// Snapshot request: each env answers status 0, its statistics, the length (u32 LE) and bytes of its snapshot.
const OP_SNAPSHOT: u8 = 3;
/// Restore request: per env its statistics, length (u32 LE) and snapshot; one status answers.
const OP_RESTORE: u8 = 4;

impl VecEnv {
    /// `n` envs of `game`, env i seeded with `seed + i`.
    pub fn new(game: Game, spec: &EnvSpec, layout: &ObjectLayout, objects: &[CategorySpec], n: usize, seed: u64, workers: &Workers) -> Result<VecEnv> {
        if n == 0 {
            return Err(Error::Invalid("a vector env needs at least one env".into()));
        }
        let rows = layout.num_rows();
        let init = |range: std::ops::Range<usize>| WorkerInit {
            game,
            spec: spec.clone(),
            objects: objects.to_vec(),
            seeds: range.map(|i| seed + i as u64).collect(),
        };
        let k = match workers {
            Workers::InProcess => 1,
            Workers::Processes { count, .. } => (*count).clamp(1, n),
        };
        let share = |w: usize| (w * n / k)..((w + 1) * n / k);
        let mut procs = Vec::with_capacity(k - 1);
        if let Workers::Processes { exe, .. } = workers {
            if k > 1 {
                // Provision the Python side here, once, before the workers need it.
                crate::provision::ensure()?;
            }
            for w in 1..k {
                procs.push(spawn(exe, &init(share(w)), share(w))?);
            }
        }
        let local = Local::new(&init(share(0)))?;
        let frame_len = spec.frames.as_ref().map_or(0, |f| f.stack * f.size * f.size);
        Ok(VecEnv { game, local, workers: procs, n, rows, frame_len })
    }

    /// Number of envs.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there is no env (never: at least one is required).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// What env 0 (always stepped in this process) shows now: its RGB screen
    /// [210, 160, 3] and its objects, for views.
    pub fn view_first(&self) -> Result<(Vec<u8>, Vec<crate::objects::GameObject>)> {
        let slot = self.local.slots.first().ok_or_else(|| Error::Invalid("no env in this process".into()))?;
        let screen = slot.env.emulator().screen_rgb()?;
        let objects = slot.env.objects().iter().flatten().cloned().collect();
        Ok((screen, objects))
    }

    /// Resets all envs; returns their first states (and frames).
    pub fn reset(&mut self) -> Result<Vec<EnvOutput>> {
        for w in self.workers.iter_mut() {
            send(w, &[OP_RESET])?;
        }
        let mut out = self.local.reset()?;
        self.collect(&mut out)?;
        Ok(out)
    }

    /// Steps every env with its action; finished episodes are reset automatically.
    pub fn step(&mut self, actions: &[usize]) -> Result<Vec<EnvOutput>> {
        if actions.len() != self.n {
            return Err(Error::Invalid(format!("{} actions for {} envs", actions.len(), self.n)));
        }
        if let Some(a) = actions.iter().find(|a| **a >= 18) {
            return Err(Error::Invalid(format!("action {a} is not one of the 18 ALE actions")));
        }
        for w in self.workers.iter_mut() {
            let mut msg = vec![OP_STEP];
            msg.extend(actions[w.envs.clone()].iter().map(|a| *a as u8));
            send(w, &msg)?;
        }
        let mut out = self.local.step(&actions[..self.local.slots.len()])?;
        self.collect(&mut out)?;
        Ok(out)
    }

    /// The complete state of all envs, those in worker processes included, and their running
    /// episode statistics (take it between steps, e.g. at an update boundary).
    pub fn snapshot(&mut self) -> Result<VecEnvSnapshot> {
        for w in self.workers.iter_mut() {
            send(w, &[OP_SNAPSHOT])?;
        }
        let mut envs = self.local.snapshot()?;
        for w in self.workers.iter_mut() {
            for _ in w.envs.clone() {
                envs.push(read_slot_snapshot(w)?);
            }
        }
        Ok(VecEnvSnapshot { envs })
    }

    /// Restores a snapshot of [`VecEnv::snapshot`] taken from a vector env of the same game,
    /// settings and number of envs (worker count and seeds may differ): the following steps are
    /// exactly those the snapshotted env would have taken. Every env snapshot is checked before
    /// any env is touched; a snapshot of another size, game or settings is an [`Error::Snapshot`].
    pub fn restore(&mut self, snapshot: &VecEnvSnapshot) -> Result<()> {
        if snapshot.envs.len() != self.n {
            return Err(Error::Snapshot(format!("the snapshot holds {} envs, this vector env has {}", snapshot.envs.len(), self.n)));
        }
        for (i, s) in snapshot.envs.iter().enumerate() {
            super::check_snapshot(self.game, &s.env).map_err(|e| match e {
                Error::Snapshot(m) => Error::Snapshot(format!("env {i}: {m}")),
                other => other,
            })?;
            if s.env.len() > MAX_ENV_SNAPSHOT {
                return Err(Error::Snapshot(format!("env {i}'s snapshot has {} bytes, more than the {MAX_ENV_SNAPSHOT} allowed", s.env.len())));
            }
        }
        for w in self.workers.iter_mut() {
            let mut msg = vec![OP_RESTORE];
            for s in &snapshot.envs[w.envs.clone()] {
                msg.extend_from_slice(&encode_stats(&s.stats));
                msg.extend_from_slice(&(s.env.len() as u32).to_le_bytes());
                msg.extend_from_slice(&s.env);
            }
            send(w, &msg)?;
        }
        let mut result = self.local.restore(&snapshot.envs[..self.local.slots.len()]);
        // Every worker answers once; read all answers to stay in step, report the first error.
        for w in self.workers.iter_mut() {
            let r = read_status(w);
            if result.is_ok() {
                result = r;
            }
        }
        result
    }

    /// Appends the workers' answers, in env order.
    fn collect(&mut self, out: &mut Vec<EnvOutput>) -> Result<()> {
        out.reserve(self.n - out.len());
        for w in self.workers.iter_mut() {
            for _ in w.envs.clone() {
                out.push(read_output(w, self.rows, self.frame_len)?);
            }
        }
        Ok(())
    }
}

impl Drop for VecEnv {
    fn drop(&mut self) {
        for w in self.workers.iter_mut() {
            let _ = w.child.kill();
            let _ = w.child.wait();
        }
    }
}

fn spawn(exe: &PathBuf, init: &WorkerInit, envs: std::ops::Range<usize>) -> Result<Worker> {
    let mut child = Command::new(exe)
        .arg("__env-worker")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| Error::Emulator(format!("cannot start the env worker {}: {e}", exe.display())))?;
    let (Some(stdin), Some(stdout), Some(mut stderr)) = (child.stdin.take(), child.stdout.take(), child.stderr.take()) else {
        return Err(Error::Emulator("env worker has no pipes".into()));
    };
    let log = Arc::new(Mutex::new(String::new()));
    let sink = Arc::clone(&log);
    std::thread::spawn(move || {
        let mut buf = [0u8; 4096];
        while let Ok(n) = stderr.read(&mut buf) {
            if n == 0 {
                break;
            }
            if let Ok(mut s) = sink.lock() {
                s.push_str(&String::from_utf8_lossy(&buf[..n]));
                let excess = s.len().saturating_sub(16_384);
                if excess > 0 {
                    s.drain(..excess);
                }
            }
        }
    });
    let mut w = Worker { child, stdin: BufWriter::new(stdin), stdout: BufReader::new(stdout), stderr: log, envs };
    let line = serde_json::to_string(init).map_err(|e| Error::Invalid(e.to_string()))?;
    w.stdin.write_all(line.as_bytes()).and_then(|_| w.stdin.write_all(b"\n")).and_then(|_| w.stdin.flush()).map_err(|e| died(&mut w, &e.to_string()))?;
    // The worker answers 0 once its envs are built, or an error.
    read_status(&mut w)?;
    Ok(w)
}

fn died(w: &mut Worker, what: &str) -> Error {
    // Give the stderr reader a moment to collect the worker's last words.
    let status = w.child.wait().ok();
    std::thread::sleep(std::time::Duration::from_millis(50));
    let log = w.stderr.lock().map(|s| s.trim().to_string()).unwrap_or_default();
    let status = status.map(|s| s.to_string()).unwrap_or_else(|| "unknown status".into());
    Error::Emulator(format!("env worker for envs {}..{} failed ({what}; {status}){}", w.envs.start, w.envs.end, if log.is_empty() { String::new() } else { format!(":\n{log}") }))
}

fn send(w: &mut Worker, msg: &[u8]) -> Result<()> {
    w.stdin.write_all(msg).and_then(|_| w.stdin.flush()).map_err(|e| died(w, &e.to_string()))
}

fn read_exact(w: &mut Worker, buf: &mut [u8]) -> Result<()> {
    w.stdout.read_exact(buf).map_err(|e| died(w, &e.to_string()))
}

fn read_status(w: &mut Worker) -> Result<()> {
    let mut b = [0u8; 1];
    read_exact(w, &mut b)?;
    match b[0] {
        0 => return Ok(()),
        1 => {}
        other => return Err(died(w, &format!("the worker's answer is corrupted (status byte {other})"))),
    }
    let mut len = [0u8; 4];
    read_exact(w, &mut len)?;
    let len = u32::from_le_bytes(len) as usize;
    if len > 1 << 20 {
        return Err(died(w, "the worker's answer is corrupted (error message too long)"));
    }
    let mut msg = vec![0u8; len];
    read_exact(w, &mut msg)?;
    Err(Error::Emulator(format!("env worker for envs {}..{}: {}", w.envs.start, w.envs.end, String::from_utf8_lossy(&msg))))
}

fn read_output(w: &mut Worker, rows: usize, frame_len: usize) -> Result<EnvOutput> {
    read_status(w)?;
    let mut head = [0u8; 4 + 1 + 4];
    read_exact(w, &mut head)?;
    let reward = f32::from_le_bytes([head[0], head[1], head[2], head[3]]);
    let flags = head[4];
    let goals = u32::from_le_bytes([head[5], head[6], head[7], head[8]]);
    let mut stats = [0u8; STATS_LEN];
    read_exact(w, &mut stats)?;
    let episode = (flags & 4 != 0).then(|| decode_stats(&stats));
    let mut buf = vec![0u8; rows * 16];
    read_exact(w, &mut buf)?;
    let state = buf.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    let frames = if flags & 8 != 0 {
        let mut f = vec![0u8; frame_len];
        read_exact(w, &mut f)?;
        Some(f)
    } else {
        None
    };
    Ok(EnvOutput { state, reward, terminated: flags & 1 != 0, truncated: flags & 2 != 0, goals, episode, frames })
}

fn read_slot_snapshot(w: &mut Worker) -> Result<SlotSnapshot> {
    read_status(w)?;
    let mut stats = [0u8; STATS_LEN];
    read_exact(w, &mut stats)?;
    let mut len = [0u8; 4];
    read_exact(w, &mut len)?;
    let len = u32::from_le_bytes(len) as usize;
    if len > MAX_ENV_SNAPSHOT {
        return Err(died(w, &format!("the worker's answer is corrupted (a snapshot of {len} bytes)")));
    }
    let mut env = vec![0u8; len];
    read_exact(w, &mut env)?;
    Ok(SlotSnapshot { stats: decode_stats(&stats), env })
}

fn write_slot_snapshot(out: &mut impl Write, s: &SlotSnapshot) -> std::io::Result<()> {
    out.write_all(&[0])?;
    out.write_all(&encode_stats(&s.stats))?;
    out.write_all(&(s.env.len() as u32).to_le_bytes())?;
    out.write_all(&s.env)
}

/// Reads the env snapshots of a restore request (the worker side).
fn read_restore_request(input: &mut impl Read, n: usize) -> Result<Vec<SlotSnapshot>> {
    let io = |e: std::io::Error| Error::Invalid(format!("worker pipe: {e}"));
    (0..n)
        .map(|_| {
            let mut stats = [0u8; STATS_LEN];
            input.read_exact(&mut stats).map_err(io)?;
            let mut len = [0u8; 4];
            input.read_exact(&mut len).map_err(io)?;
            let len = u32::from_le_bytes(len) as usize;
            if len > MAX_ENV_SNAPSHOT {
                return Err(Error::Invalid(format!("worker: corrupted restore request (a snapshot of {len} bytes)")));
            }
            let mut env = vec![0u8; len];
            input.read_exact(&mut env).map_err(io)?;
            Ok(SlotSnapshot { stats: decode_stats(&stats), env })
        })
        .collect()
}

fn write_output(out: &mut impl Write, o: EnvOutput) -> std::io::Result<()> {
    out.write_all(&[0])?;
    out.write_all(&o.reward.to_le_bytes())?;
    let flags = u8::from(o.terminated) | (u8::from(o.truncated) << 1) | (u8::from(o.episode.is_some()) << 2) | (u8::from(o.frames.is_some()) << 3);
    out.write_all(&[flags])?;
    out.write_all(&o.goals.to_le_bytes())?;
    out.write_all(&encode_stats(&o.episode.unwrap_or_else(zero_stats)))?;
    for v in o.state {
        out.write_all(&v.to_le_bytes())?;
    }
    if let Some(f) = o.frames {
        out.write_all(&f)?;
    }
    Ok(())
}

/// The protocol channel of a worker: the process's standard output, moved to a new descriptor,
/// with standard output itself pointed at standard error, so that anything a library prints
/// (the ALE's banner, pip) can never corrupt the protocol.
#[cfg(unix)]
pub fn protocol_stdout() -> Result<std::fs::File> {
    use std::os::fd::FromRawFd;
    // SAFETY: plain descriptor calls on this process's own standard streams; the new descriptor
    // from dup is owned by the returned File alone.
    unsafe {
        let fd = libc::dup(1);
        if fd < 0 || libc::dup2(2, 1) < 0 {
            return Err(Error::Invalid(format!("worker: cannot set up its output ({})", std::io::Error::last_os_error())));
        }
        Ok(std::fs::File::from_raw_fd(fd))
    }
}

/// The worker side: reads the init line, builds its envs, then serves reset, step, snapshot and
/// restore requests on `input` until it closes. Errors are sent back as messages; only broken
/// pipes end it.
pub fn worker_main(input: impl Read, output: impl Write) -> Result<()> {
    let mut input = BufReader::new(input);
    let mut output = BufWriter::new(output);
    let mut line = String::new();
    std::io::BufRead::read_line(&mut input, &mut line).map_err(|e| Error::Invalid(format!("worker init: {e}")))?;
    let io = |e: std::io::Error| Error::Invalid(format!("worker pipe: {e}"));
    let fail = |out: &mut BufWriter<_>, e: &Error| -> std::io::Result<()> {
        let msg = e.to_string();
        out.write_all(&[1])?;
        out.write_all(&(msg.len() as u32).to_le_bytes())?;
        out.write_all(msg.as_bytes())?;
        out.flush()
    };
    let init: WorkerInit = match serde_json::from_str(&line) {
        Ok(i) => i,
        Err(e) => {
            fail(&mut output, &Error::Invalid(format!("bad init line: {e}"))).map_err(io)?;
            return Ok(());
        }
    };
    let mut local = match Local::new(&init) {
        Ok(l) => l,
        Err(e) => {
            fail(&mut output, &e).map_err(io)?;
            return Ok(());
        }
    };
    output.write_all(&[0]).and_then(|_| output.flush()).map_err(io)?;
    let n = init.seeds.len();
    let mut op = [0u8; 1];
    let mut actions = vec![0u8; n];
    loop {
        if input.read_exact(&mut op).is_err() {
            return Ok(()); // the parent closed the pipe
        }
        match op[0] {
            OP_RESET | OP_STEP => {
                let result = if op[0] == OP_RESET {
                    local.reset()
                } else {
                    input.read_exact(&mut actions).map_err(io)?;
                    let acts: Vec<usize> = actions.iter().map(|a| *a as usize).collect();
                    local.step(&acts)
                };
                match result {
                    Ok(outs) => {
                        for o in outs {
                            write_output(&mut output, o).map_err(io)?;
                        }
                    }
                    Err(e) => {
                        // One error answers for all envs of this worker.
                        fail(&mut output, &e).map_err(io)?;
                        return Err(e);
                    }
                }
            }
            OP_SNAPSHOT => match local.snapshot() {
                Ok(snaps) => {
                    for s in &snaps {
                        write_slot_snapshot(&mut output, s).map_err(io)?;
                    }
                }
                Err(e) => {
                    fail(&mut output, &e).map_err(io)?;
                    return Err(e);
                }
            },
            OP_RESTORE => {
                let snaps = match read_restore_request(&mut input, n) {
                    Ok(s) => s,
                    Err(e) => {
                        // The request cannot be framed any more: answer and stop.
                        fail(&mut output, &e).map_err(io)?;
                        return Err(e);
                    }
                };
                // A refused snapshot is answered; the worker goes on serving.
                match local.restore(&snaps) {
                    Ok(()) => output.write_all(&[0]).map_err(io)?,
                    Err(e) => fail(&mut output, &e).map_err(io)?,
                }
            }
            other => return Err(Error::Invalid(format!("worker: unknown request {other}"))),
        }
        output.flush().map_err(io)?;
    }
}
