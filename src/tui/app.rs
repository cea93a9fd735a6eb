//! The TUI's state: what the trainer reported (events, metrics history, the latest snapshot) and
//! what the user chose (predicate, source, panel). Pure: keys go in, [`Action`]s for the
//! trainer come out, so it is tested without a terminal or a trainer.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

use crate::train::{Event, Metrics, Snapshot};

/// Which valuation of the current predicate the concepts panel shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// The learned valuation.
    Learned,
    /// Its proxy.
    Proxy,
    /// BlendRL's hand-crafted valuation.
    Handcrafted,
    /// All three side by side.
    SideBySide,
}

impl Source {
    /// Its label.
    pub fn label(self) -> &'static str {
        match self {
            Source::Learned => "learned",
            Source::Proxy => "proxy",
            Source::Handcrafted => "handcrafted",
            Source::SideBySide => "side by side",
        }
    }
}

/// The panels of the screen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Panel {
    /// Concept heatmaps (Fig. 5.1).
    Concepts,
    /// The game frame.
    Game,
    /// β and clause weights (Fig. 5.3, 5.4).
    Blending,
    /// Curves of return, goals, losses and SPS.
    Progress,
}

impl Panel {
    /// All panels, in focus order.
    pub const ALL: [Panel; 4] = [Panel::Concepts, Panel::Game, Panel::Blending, Panel::Progress];

    /// The next panel in focus order.
    pub fn next(self) -> Panel {
        let i = Panel::ALL.iter().position(|p| *p == self).unwrap_or(0);
        Panel::ALL[(i + 1) % Panel::ALL.len()]
    }
}

/// What the user asked of the trainer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Action {
    /// Pause after the current update.
    Pause,
    /// Go on.
    Resume,
    /// Write a checkpoint.
    SaveCheckpoint,
    /// Re-read the proxies and align to them.
    ReloadProxies,
    /// Open this proxy file in $EDITOR, then reload the proxies.
    Edit(PathBuf),
    /// Stop training (final checkpoint) and leave.
    Quit,
}

/// Where the run stands, for the status line.
#[derive(Debug, Clone, Default)]
pub struct RunLabel {
    /// The game.
    pub game: String,
    /// The stage (1 or 2).
    pub stage: u8,
    /// Updates of the whole stage.
    pub total_updates: usize,
    /// Updates done before this session (a resumed run).
    pub first_update: usize,
    /// Agent steps of the whole stage.
    pub total_steps: u64,
    /// The run folder.
    pub out: PathBuf,
}

/// How a predicate's proxy can be edited: its file, or why not.
pub type Editable = Result<PathBuf, String>;

/// Most metrics lines kept for the curves.
pub const HISTORY: usize = 20_000;

/// The whole UI state.
#[derive(Debug, Clone)]
pub struct App {
    /// The run.
    pub label: RunLabel,
    /// Metrics lines of the updates seen, oldest first.
    pub history: Vec<Metrics>,
    /// The latest snapshot.
    pub snapshot: Option<Snapshot>,
    /// Index of the shown predicate in the snapshot's concepts.
    pub predicate: usize,
    /// The shown valuation.
    pub source: Source,
    /// The focused panel.
    pub focus: Panel,
    /// Whether the focused panel fills the screen.
    pub zoom: bool,
    /// Whether the trainer reported being paused.
    pub paused: bool,
    /// Whether a stop was requested.
    pub stopping: bool,
    /// Whether the trainer finished (or failed).
    pub finished: bool,
    /// The trainer's error, if it failed.
    pub failed: Option<String>,
    /// Whether the key help is shown.
    pub help: bool,
    /// The last message for the status line.
    pub message: String,
    /// Colours (false: the ASCII ramp, for NO_COLOR).
    pub color: bool,
    /// Time since the UI started.
    pub elapsed: Duration,
    /// Per predicate, its proxy file or why it cannot be edited.
    pub editable: BTreeMap<String, Editable>,
    /// Updates done in this session when `elapsed` was last set, for the ETA.
    updates_seen: usize,
}

impl App {
    /// A fresh state for `label`; `color` false selects the ASCII ramp.
    pub fn new(label: RunLabel, color: bool) -> App {
        App {
            label,
            history: Vec::new(),
            snapshot: None,
            predicate: 0,
            source: Source::Learned,
            focus: Panel::Concepts,
            zoom: false,
            paused: false,
            stopping: false,
            finished: false,
            failed: None,
            help: false,
            message: "starting… (? shows the keys)".into(),
            color,
            elapsed: Duration::ZERO,
            editable: BTreeMap::new(),
            updates_seen: 0,
        }
    }

    /// Takes in one trainer event.
    pub fn on_event(&mut self, event: Event) {
        match event {
            Event::Update(m) => {
                self.updates_seen += 1;
                if self.history.len() >= HISTORY {
                    self.history.remove(0);
                }
                self.history.push(m);
                // Messages stay until something new happens; only the start-up ones give way.
                if !self.stopping && !self.paused && (self.message.starts_with("starting") || self.message.starts_with("resum")) {
                    self.message = "training".into();
                }
            }
            Event::Checkpoint(p) => self.message = format!("checkpoint {}", p.display()),
            Event::Paused => {
                self.paused = true;
                self.message = "paused (p resumes)".into();
            }
            Event::Resumed => {
                self.paused = false;
                self.message = "resumed".into();
            }
            Event::Finished => {
                self.finished = true;
                self.message = "finished".into();
            }
            Event::Failed(e) => {
                self.finished = true;
                self.message = format!("training failed: {e}");
                self.failed = Some(e);
            }
            Event::ProxiesReloaded(n) => self.message = format!("proxies reloaded for {n} predicates; aligning to them"),
            Event::ProxiesRejected(e) => self.message = format!("new proxies rejected (previous ones stay): {e}"),
        }
    }

    /// Takes in a snapshot, keeping the shown predicate by name when it is still there.
    pub fn on_snapshot(&mut self, snapshot: Snapshot) {
        let name = self.predicate_name().map(str::to_string);
        self.predicate = name.and_then(|n| snapshot.concepts.iter().position(|c| c.predicate == n)).unwrap_or(0);
        self.snapshot = Some(snapshot);
    }

    /// Whether the latest snapshot is older than the latest update seen.
    pub fn wants_snapshot(&self) -> bool {
        match (&self.snapshot, self.last_update()) {
            (None, _) => true,
            (Some(s), Some(u)) => s.update < u,
            (Some(_), None) => false,
        }
    }

    /// The `update` of the last metrics line.
    pub fn last_update(&self) -> Option<usize> {
        self.history.last().and_then(|m| m.get("update")).and_then(|v| v.as_u64()).map(|u| u as usize)
    }

    /// The current update (of the metrics, else the snapshot, else the start).
    pub fn update(&self) -> usize {
        self.last_update().or(self.snapshot.as_ref().map(|s| s.update)).unwrap_or(self.label.first_update)
    }

    /// The last global step.
    pub fn global_step(&self) -> u64 {
        self.history.last().and_then(|m| m.get("global_step")).and_then(|v| v.as_u64()).unwrap_or(0)
    }

    /// The shown predicate's name.
    pub fn predicate_name(&self) -> Option<&str> {
        self.snapshot.as_ref().and_then(|s| s.concepts.get(self.predicate)).map(|c| c.predicate.as_str())
    }

    /// Sets the time since start.
    pub fn set_elapsed(&mut self, elapsed: Duration) {
        self.elapsed = elapsed;
    }

    /// Time left at this session's pace, once an update was done.
    pub fn eta(&self) -> Option<Duration> {
        if self.updates_seen == 0 {
            return None;
        }
        let left = self.label.total_updates.saturating_sub(self.update());
        Some(self.elapsed.mul_f64(left as f64 / self.updates_seen as f64))
    }

    /// Takes in a key press; returns what the trainer should do.
    pub fn on_key(&mut self, key: KeyEvent) -> Option<Action> {
        let ctrl = key.modifiers.contains(KeyModifiers::CONTROL);
        if self.help && !matches!(key.code, KeyCode::Char('q') | KeyCode::Char('c')) {
            self.help = false;
            return None;
        }
        let n = self.snapshot.as_ref().map_or(0, |s| s.concepts.len());
        match key.code {
            KeyCode::Char('c') if ctrl => return self.quit(),
            KeyCode::Char('q') => return self.quit(),
            KeyCode::Char('?') => self.help = true,
            KeyCode::Esc => self.zoom = false,
            KeyCode::Char('p') | KeyCode::Char(' ') => {
                return if self.stopping {
                    None
                } else if self.paused {
                    self.message = "resuming…".into();
                    Some(Action::Resume)
                } else {
                    self.message = "pausing after the current update…".into();
                    Some(Action::Pause)
                };
            }
            KeyCode::Right | KeyCode::Char('l') | KeyCode::Char('n') if n > 0 => self.predicate = (self.predicate + 1) % n,
            KeyCode::Left | KeyCode::Char('h') | KeyCode::Char('b') if n > 0 => self.predicate = (self.predicate + n - 1) % n,
            KeyCode::Tab => self.focus = self.focus.next(),
            KeyCode::Char('z') | KeyCode::Enter => self.zoom = !self.zoom,
            KeyCode::Char('1') => self.source = Source::Learned,
            KeyCode::Char('2') => self.source = Source::Proxy,
            KeyCode::Char('3') => self.source = Source::Handcrafted,
            KeyCode::Char('4') => self.source = Source::SideBySide,
            KeyCode::Char('s') => {
                self.message = "checkpoint requested…".into();
                return Some(Action::SaveCheckpoint);
            }
            KeyCode::Char('r') => {
                self.message = "reloading proxies…".into();
                return Some(Action::ReloadProxies);
            }
            KeyCode::Char('e') => {
                let Some(name) = self.predicate_name().map(str::to_string) else {
                    self.message = "no predicate to edit yet".into();
                    return None;
                };
                match self.editable.get(&name) {
                    Some(Ok(path)) => return Some(Action::Edit(path.clone())),
                    Some(Err(why)) => self.message = format!("{name}: {why}"),
                    None => self.message = format!("{name} has no proxy in this config"),
                }
            }
            _ => {}
        }
        None
    }

    fn quit(&mut self) -> Option<Action> {
        if self.stopping {
            return None;
        }
        self.stopping = true;
        self.message = "stopping… (finishing the update, writing the final checkpoint)".into();
        Some(Action::Quit)
    }
}
