//! The emulator bridge: the Arcade Learning Environment of ale-py 0.12.1 (which bundles the
//! Kangaroo and Seaquest ROMs), driven through pyo3. This is the only module that touches Python;
//! plain Rust values leave it, and Python errors are formatted (with their traceback) while the
//! interpreter is still attached.
//!
//! The ALE runs with frame skip 1: the env layer repeats frames itself so that game
//! modifications can write RAM before every emulated frame, as HackAtari does. Sticky actions
//! (probability 0.25 by default) are applied by the ALE per frame, as in the v5 environments.

use std::ffi::CString;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBytes, PyModule};

use crate::env::modifications::Write;
use crate::error::{Error, Result};
use crate::provision;

const GLUE: &str = include_str!("emulator.py");

/// Emulator settings (ALE v5 defaults).
#[derive(Debug, Clone, PartialEq)]
pub struct EmulatorSettings {
    /// Probability that the previous action is repeated, per frame (sticky actions).
    pub repeat_action_probability: f64,
    /// Frame cap of an episode (truncation).
    pub max_frames: u32,
    /// Game mode (None: the ROM's default).
    pub mode: Option<i32>,
    /// Difficulty (None: the ROM's default).
    pub difficulty: Option<i32>,
}

impl Default for EmulatorSettings {
    fn default() -> Self {
        EmulatorSettings { repeat_action_probability: 0.25, max_frames: 108_000, mode: None, difficulty: None }
    }
}

/// Screen height in pixels.
pub const SCREEN_HEIGHT: usize = 210;
/// Screen width in pixels.
pub const SCREEN_WIDTH: usize = 160;

static GLUE_MODULE: PyOnceLock<std::result::Result<Py<PyModule>, String>> = PyOnceLock::new();

fn py_err(py: Python<'_>, what: &str, e: PyErr) -> Error {
    let tb = e.traceback(py).and_then(|t| t.format().ok()).unwrap_or_default();
    Error::Emulator(format!("{what}: {e}\n{tb}").trim_end().to_string())
}

/// The glue module, loaded once after adding the provisioned site-packages to the path.
/// `PyOnceLock` (not `std::sync::OnceLock`): imports release the GIL, and another thread
/// waiting on a plain once-lock while holding the GIL would deadlock.
fn glue(py: Python<'_>) -> Result<Bound<'_, PyModule>> {
    let module = GLUE_MODULE.get_or_init(py, || {
        let env = provision::ensure().map_err(|e| e.to_string())?;
        let load = || -> PyResult<Py<PyModule>> {
            let site = py.import("site")?;
            site.call_method1("addsitedir", (env.site_packages.display().to_string(),))?;
            let code = CString::new(GLUE).map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
            let m = PyModule::from_code(py, &code, c"groundrl_emulator.py", c"groundrl_emulator")?;
            m.call_method0("check")?;
            Ok(m.unbind())
        };
        load().map_err(|e| {
            let fix = if std::env::var_os("GROUNDRL_VENV").is_some() {
                format!("install them there with `{}/bin/pip install {}`, or unset GROUNDRL_VENV", env.root.display(), provision::PINS.join(" "))
            } else {
                format!("remove {} so that groundrl provisions it again", env.root.display())
            };
            format!("ale-py could not be loaded from {} ({e}); {fix}", env.root.display())
        })
    });
    match module {
        Ok(m) => Ok(m.bind(py).clone()),
        Err(msg) => Err(Error::Python(msg.clone())),
    }
}

/// A RAM write as the glue reads it: index, value, conditions (index, op, a, b).
type EncodedWrite = (usize, u8, Vec<(usize, u8, u8, u8)>);

/// The glue's `frames` result: reward, game over, truncated, lives, RAM, screens.
type FramesTuple = (i32, bool, bool, i32, Vec<u8>, Vec<Vec<u8>>);

/// What [`Emulator::frames`] returns.
#[derive(Debug, Clone)]
pub struct Frames {
    /// Summed reward.
    pub reward: i32,
    /// The game is over.
    pub game_over: bool,
    /// ALE's frame cap cut the episode.
    pub truncated: bool,
    /// Lives left.
    pub lives: i32,
    /// RAM after the last frame.
    pub ram: [u8; 128],
    /// RGB screens of the last two frames (oldest first), when asked for.
    pub screens: Vec<Vec<u8>>,
}

/// One Arcade Learning Environment with a loaded ROM.
pub struct Emulator {
    ale: Py<PyAny>,
    actions: Vec<Py<PyAny>>,
    rom: String,
    settings: EmulatorSettings,
    /// The last write lists and their Python form (they rarely change between steps).
    writes_cache: Vec<(Vec<Write>, Py<PyAny>)>,
}

impl std::fmt::Debug for Emulator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Emulator").field("rom", &self.rom).field("settings", &self.settings).finish()
    }
}

impl Emulator {
    /// An emulator for `game` (an ALE ROM name: `kangaroo`, `seaquest`), loaded and reset with
    /// `seed` (seeded as gymnasium's `reset(seed=…)` does).
    pub fn new(game: &str, settings: &EmulatorSettings, seed: u64) -> Result<Emulator> {
        // Provision before taking the GIL: creating the virtualenv can take minutes.
        provision::ensure()?;
        Python::attach(|py| {
            let g = glue(py)?;
            let rom: Option<String> = g.call_method1("rom_path", (game,)).and_then(|r| r.extract()).map_err(|e| py_err(py, "looking up the ROM", e))?;
            let rom = rom.ok_or_else(|| Error::Python(format!("ale-py {} bundles no ROM named '{game}'", "0.12.1")))?;
            let ale = g
                .call_method1("make", (settings.repeat_action_probability, settings.max_frames))
                .map_err(|e| py_err(py, "creating the ALE", e))?;
            let mut emu = Emulator { ale: ale.unbind(), actions: Vec::new(), rom, settings: settings.clone(), writes_cache: Vec::new() };
            emu.load(py, seed)?;
            let actions: Vec<Py<PyAny>> = g.call_method1("actions", (emu.ale.bind(py),)).and_then(|a| a.extract()).map_err(|e| py_err(py, "reading the action set", e))?;
            if actions.len() != 18 {
                return Err(Error::Emulator(format!("expected 18 ALE actions, got {}", actions.len())));
            }
            emu.actions = actions;
            Ok(emu)
        })
    }

    fn load(&mut self, py: Python<'_>, seed: u64) -> Result<()> {
        let g = glue(py)?;
        g.call_method1("load", (self.ale.bind(py), &self.rom, seed, self.settings.mode, self.settings.difficulty))
            .map_err(|e| py_err(py, &format!("loading {}", self.rom), e))?;
        Ok(())
    }

    /// Resets the game: with a seed, the ALE is re-seeded and the ROM reloaded (gymnasium's
    /// `reset(seed=s)`); without, only the game is reset and the random streams continue.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<()> {
        Python::attach(|py| match seed {
            Some(s) => self.load(py, s),
            None => self.ale.bind(py).call_method0("reset_game").map(|_| ()).map_err(|e| py_err(py, "reset", e)),
        })
    }

    /// Emulates one frame with ALE action `action` (0–17); returns the frame's reward.
    pub fn act(&mut self, action: usize) -> Result<i32> {
        let a = self.actions.get(action).ok_or_else(|| Error::Invalid(format!("action {action} is not one of the 18 ALE actions")))?;
        Python::attach(|py| {
            let r = self.ale.bind(py).call_method1("act", (a.bind(py),)).map_err(|e| py_err(py, "act", e))?;
            let r: f64 = r.extract().map_err(|e| py_err(py, "reading the reward", e))?;
            Ok(r as i32)
        })
    }

    /// The 128 bytes of RAM.
    pub fn ram(&self) -> Result<[u8; 128]> {
        Python::attach(|py| {
            let arr = self.ale.bind(py).call_method0("getRAM").map_err(|e| py_err(py, "getRAM", e))?;
            let bytes = arr.call_method0("tobytes").map_err(|e| py_err(py, "getRAM", e))?;
            let bytes = bytes.cast::<PyBytes>().map_err(|e| Error::Emulator(format!("getRAM returned no bytes: {e}")))?;
            bytes.as_bytes().try_into().map_err(|_| Error::Emulator("getRAM did not return 128 bytes".into()))
        })
    }

    /// Emulates `n` frames with `action` in one call (HackAtari's loop: `first_writes` before
    /// the first frame, `writes` before each later one, each write made only if its conditions
    /// hold on the RAM before that frame; an early game over skips to the final frame). Returns
    /// the reward, game over, the RAM after the last frame, and with `screens` the RGB screens
    /// of the last two frames, oldest first.
    pub fn frames(&mut self, action: usize, n: u32, first_writes: &[Write], writes: &[Write], screens: bool) -> Result<Frames> {

        if action >= self.actions.len() {
            return Err(Error::Invalid(format!("action {action} is not one of the 18 ALE actions")));
        }
        Python::attach(|py| {
            let g = glue(py)?;
            let a = self.actions[action].clone_ref(py);
            let first = self.python_writes(py, first_writes)?;
            let later = self.python_writes(py, writes)?;
            let r = g
                .call_method1("frames", (self.ale.bind(py), a.bind(py), n, first, later, screens))
                .map_err(|e| py_err(py, "frames", e))?;
            let (reward, game_over, truncated, lives, ram, screens): FramesTuple = r.extract().map_err(|e| py_err(py, "frames", e))?;
            let ram = ram.try_into().map_err(|_| Error::Emulator("getRAM did not return 128 bytes".into()))?;
            Ok(Frames { reward, game_over, truncated, lives, ram, screens })
        })
    }

    /// The Python list of `writes`, built once per distinct list.
    fn python_writes<'py>(&mut self, py: Python<'py>, writes: &[Write]) -> Result<Bound<'py, PyAny>> {
        if let Some((_, obj)) = self.writes_cache.iter().find(|(w, _)| w.as_slice() == writes) {
            return Ok(obj.bind(py).clone());
        }
        let encoded: Vec<EncodedWrite> =
            writes.iter().map(|w| (w.idx, w.val, w.when.iter().map(|c| c.encode()).collect())).collect();
        let obj = encoded.into_pyobject(py).map_err(|e| py_err(py, "encoding RAM writes", e))?.into_any();
        if self.writes_cache.len() >= 8 {
            self.writes_cache.remove(0);
        }
        self.writes_cache.push((writes.to_vec(), obj.clone().unbind()));
        Ok(obj)
    }

    /// The complete emulator state as bytes: the ALE's machine state, its random generator
    /// (sticky actions draw from it), its episode frame counter (truncation at `max_frames`),
    /// and the action sticky actions repeat, which the ALE keeps outside its own state (the
    /// glue follows it). [`Emulator::restore`] on an emulator of the same ROM and settings
    /// continues exactly. The glue's write lists are only a cache and are not part of it.
    pub fn snapshot(&self) -> Result<Vec<u8>> {
        Python::attach(|py| {
            let g = glue(py)?;
            let b = g.call_method1("snapshot", (self.ale.bind(py),)).map_err(|e| py_err(py, "snapshot", e))?;
            let b = b.cast::<PyBytes>().map_err(|e| Error::Emulator(format!("snapshot returned no bytes: {e}")))?;
            Ok(b.as_bytes().to_vec())
        })
    }

    /// Restores a state of [`Emulator::snapshot`]. A state of another ROM or a truncated one is
    /// refused (the emulator is then unchanged); the ALE does not detect every corruption, so
    /// callers that read states from files protect them with a checksum (as the env layer does).
    /// The screen is that of the next emulated frame: read it after an [`Emulator::act`].
    pub fn restore(&mut self, state: &[u8]) -> Result<()> {
        Python::attach(|py| {
            let g = glue(py)?;
            g.call_method1("restore", (self.ale.bind(py), PyBytes::new(py, state)))
                .map(|_| ())
                .map_err(|e| py_err(py, &format!("restoring a {} state", self.rom_name()), e))
        })
    }

    /// The ROM's file name, for messages.
    fn rom_name(&self) -> &str {
        std::path::Path::new(&self.rom).file_stem().and_then(|s| s.to_str()).unwrap_or(&self.rom)
    }

    /// Writes one RAM byte (game modifications).
    pub fn set_ram(&mut self, index: usize, value: u8) -> Result<()> {
        if index >= 128 {
            return Err(Error::Invalid(format!("RAM index {index} is outside 0–127")));
        }
        Python::attach(|py| {
            self.ale.bind(py).call_method1("setRAM", (index, value)).map(|_| ()).map_err(|e| py_err(py, "setRAM", e))
        })
    }

    /// Whether the game is over (not counting truncation).
    pub fn game_over(&self) -> Result<bool> {
        Python::attach(|py| {
            self.ale.bind(py).call_method1("game_over", (false,)).and_then(|v| v.extract()).map_err(|e| py_err(py, "game_over", e))
        })
    }

    /// Whether the frame cap truncated the episode.
    pub fn truncated(&self) -> Result<bool> {
        Python::attach(|py| {
            self.ale.bind(py).call_method0("game_truncated").and_then(|v| v.extract()).map_err(|e| py_err(py, "game_truncated", e))
        })
    }

    /// Lives left.
    pub fn lives(&self) -> Result<i32> {
        Python::attach(|py| self.ale.bind(py).call_method0("lives").and_then(|v| v.extract()).map_err(|e| py_err(py, "lives", e)))
    }

    /// The screen as 210×160 grayscale bytes (ALE's luminance, row-major).
    pub fn screen_grayscale(&self) -> Result<Vec<u8>> {
        self.screen("getScreenGrayscale", SCREEN_HEIGHT * SCREEN_WIDTH)
    }

    /// The screen as 210×160×3 RGB bytes.
    pub fn screen_rgb(&self) -> Result<Vec<u8>> {
        self.screen("getScreenRGB", SCREEN_HEIGHT * SCREEN_WIDTH * 3)
    }

    fn screen(&self, method: &str, len: usize) -> Result<Vec<u8>> {
        Python::attach(|py| {
            let arr = self.ale.bind(py).call_method0(method).map_err(|e| py_err(py, method, e))?;
            let bytes = arr.call_method0("tobytes").map_err(|e| py_err(py, method, e))?;
            let bytes = bytes.cast::<PyBytes>().map_err(|e| Error::Emulator(format!("{method} returned no bytes: {e}")))?;
            let v = bytes.as_bytes().to_vec();
            if v.len() != len {
                return Err(Error::Emulator(format!("{method} returned {} bytes, expected {len}", v.len())));
            }
            Ok(v)
        })
    }
}
