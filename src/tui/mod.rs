//! The terminal UI over a running trainer (issue 7): concept heatmaps of every learned spatial
//! predicate for the learned valuation, its proxy and the hand-crafted one (Fig. 5.1), β over
//! the current episode (Fig. 5.3), the clause weights of both programs (Fig. 5.4), progress
//! curves (return, goals, every loss term with L_CA and its annealed coefficient, SPS), the
//! current game frame, and keys to pause, checkpoint, reload or edit proxies and quit.
//!
//! It is a view: the trainer runs on its own thread ([`crate::train::spawn`]); the UI only
//! drains [`TrainerHandle::events`] and reads the latest-wins [`TrainerHandle::snapshot`], and
//! draws at most [`FRAME_INTERVAL`] apart, so a slow or frozen terminal never slows training.
//! [`App`] holds all state and is pure (keys in, [`Action`]s out); [`App::render`] draws it into
//! any ratatui buffer, which is what the tests use.

pub mod app;
pub mod ui;
pub mod widgets;

#[cfg(test)]
mod tests;

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use ratatui::backend::Backend;
use ratatui::crossterm::event::{self, Event as TermEvent, KeyEventKind};
use ratatui::Terminal;

pub use app::{Action, App, Panel, RunLabel, Source};
pub use crate::proxy::editable_proxies;

use crate::error::{Error, Result};
use crate::train::TrainerHandle;

/// Shortest time between two draws (at most ten a second).
pub const FRAME_INTERVAL: Duration = Duration::from_millis(100);

/// Longest time between two draws when nothing changes (the clock in the status line).
pub const IDLE_REDRAW: Duration = Duration::from_millis(500);

/// Whether colours are off: the `NO_COLOR` convention (set and not empty).
pub fn no_color() -> bool {
    std::env::var_os("NO_COLOR").is_some_and(|v| !v.is_empty())
}

/// Why [`event_loop`] returned.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Exit {
    /// The trainer finished (after a quit, or all its steps); the terminal can be restored.
    Done,
    /// The user asked to edit this file; the caller leaves the UI, runs the editor, reloads the
    /// proxies and calls [`event_loop`] again.
    Edit(std::path::PathBuf),
}

fn term_err(e: impl std::fmt::Display) -> Error {
    Error::Terminal(e.to_string())
}

/// Applies a user action to the trainer; an edit is returned for the caller.
fn apply(handle: &TrainerHandle, action: Action) -> Option<std::path::PathBuf> {
    match action {
        Action::Pause => handle.pause(),
        Action::Resume => handle.resume(),
        Action::SaveCheckpoint => handle.save_checkpoint(),
        Action::ReloadProxies => handle.reload_proxies(),
        Action::Quit => handle.stop(),
        Action::Edit(path) => return Some(path),
    }
    None
}

/// Runs the UI on `terminal` until the trainer finished or the user asks to edit a file. Key
/// presses come from crossterm (polled briefly, so the loop also drains the trainer's events);
/// `interrupted` (e.g. set by a SIGINT handler) counts as quit.
pub fn event_loop<B: Backend>(
    terminal: &mut Terminal<B>,
    handle: &TrainerHandle,
    app: &mut App,
    started: Instant,
    interrupted: Option<&AtomicBool>,
) -> Result<Exit>
where
    B::Error: std::fmt::Display,
{
    let mut last_draw: Option<Instant> = None;
    let mut dirty = true;
    loop {
        let mut edit = None;
        if event::poll(Duration::from_millis(25)).map_err(term_err)? {
            match event::read().map_err(term_err)? {
                TermEvent::Key(key) if key.kind == KeyEventKind::Press => {
                    if let Some(action) = app.on_key(key) {
                        edit = apply(handle, action);
                    }
                    dirty = true;
                }
                TermEvent::Resize(_, _) => {
                    terminal.autoresize().map_err(term_err)?;
                    dirty = true;
                }
                _ => {}
            }
        }
        if interrupted.is_some_and(|i| i.swap(false, Ordering::SeqCst)) {
            if let Some(action) = app.on_key(event::KeyEvent::new(event::KeyCode::Char('q'), event::KeyModifiers::NONE)) {
                apply(handle, action);
            }
            dirty = true;
        }
        for e in handle.events() {
            dirty = true;
            app.on_event(e);
        }
        if app.wants_snapshot() {
            if let Some(s) = handle.snapshot() {
                if app.snapshot.as_ref().is_none_or(|old| old.update != s.update) {
                    app.on_snapshot(s);
                    dirty = true;
                }
            }
        }
        if let Some(path) = edit {
            return Ok(Exit::Edit(path));
        }
        if app.finished {
            app.set_elapsed(started.elapsed());
            terminal.draw(|f| f.render_widget(&*app, f.area())).map_err(term_err)?;
            return Ok(Exit::Done);
        }
        let since = last_draw.map_or(Duration::MAX, |t| t.elapsed());
        if (dirty && since >= FRAME_INTERVAL) || since >= IDLE_REDRAW {
            app.set_elapsed(started.elapsed());
            terminal.draw(|f| f.render_widget(&*app, f.area())).map_err(term_err)?;
            last_draw = Some(Instant::now());
            dirty = false;
        }
    }
}

/// Runs `editor` (or `$VISUAL`/`$EDITOR`, else `vi`) on `path` and waits for it.
fn run_editor(path: &Path) -> std::result::Result<(), String> {
    let editor = std::env::var("VISUAL").or_else(|_| std::env::var("EDITOR")).unwrap_or_else(|_| "vi".into());
    let mut parts = editor.split_whitespace();
    let program = parts.next().unwrap_or("vi");
    let status = std::process::Command::new(program).args(parts).arg(path).status().map_err(|e| format!("cannot run {editor}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("{editor} exited with {status}"))
    }
}

/// Opens the terminal UI over `handle` until training finished (all steps done, or the user quit
/// and the final checkpoint is written), then restores the terminal and joins the trainer. The
/// terminal is restored on panic too (ratatui's hook). `interrupted` counts as quit.
pub fn run(handle: TrainerHandle, mut app: App, interrupted: Option<&AtomicBool>) -> Result<()> {
    let started = Instant::now();
    let mut terminal = ratatui::try_init().map_err(term_err)?;
    let outcome = loop {
        match event_loop(&mut terminal, &handle, &mut app, started, interrupted) {
            Ok(Exit::Done) => break Ok(()),
            Ok(Exit::Edit(path)) => {
                ratatui::restore();
                let edited = run_editor(&path);
                let back = ratatui::crossterm::terminal::enable_raw_mode()
                    .and_then(|_| ratatui::crossterm::execute!(std::io::stdout(), ratatui::crossterm::terminal::EnterAlternateScreen))
                    .and_then(|_| terminal.clear());
                if let Err(e) = back {
                    break Err(term_err(e));
                }
                match edited {
                    Ok(()) => {
                        handle.reload_proxies();
                        app.message = format!("edited {}; reloading proxies…", path.display());
                    }
                    Err(e) => app.message = e,
                }
            }
            Err(e) => break Err(e),
        }
    };
    ratatui::restore();
    if outcome.is_err() {
        handle.stop();
    }
    let joined = handle.join();
    outcome?;
    match app.failed {
        Some(e) => Err(Error::Invalid(format!("training failed: {e}"))),
        None => joined,
    }
}
