//! End to end: the real binary's terminal UI in a tmux pseudo-terminal. It waits for the first
//! update, switches the predicate, pauses, quits, and checks that the final checkpoint exists.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

const TMUX: &str = "/usr/bin/tmux";

/// A tmux server on its own socket, killed on drop whatever happens.
struct Tmux {
    socket: String,
}

impl Tmux {
    fn cmd(&self, args: &[&str]) -> std::process::Output {
        Command::new(TMUX).arg("-L").arg(&self.socket).args(args).output().expect("running tmux")
    }

    fn screen(&self) -> String {
        String::from_utf8_lossy(&self.cmd(&["capture-pane", "-p", "-t", "ui"]).stdout).into_owned()
    }

    fn keys(&self, keys: &str) {
        let out = self.cmd(&["send-keys", "-t", "ui", keys]);
        assert!(out.status.success(), "send-keys {keys}: {}", String::from_utf8_lossy(&out.stderr));
    }

    /// Polls the screen until `done` holds, or panics with the last screen after `timeout`.
    fn wait_for(&self, what: &str, timeout: Duration, done: impl Fn(&str) -> bool) -> String {
        let start = Instant::now();
        loop {
            let s = self.screen();
            if done(&s) {
                return s;
            }
            if start.elapsed() > timeout {
                panic!("timed out after {timeout:?} waiting for {what}; screen:\n{s}");
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = Command::new(TMUX).arg("-L").arg(&self.socket).arg("kill-server").output();
    }
}

/// The update number of the status line (`│ update N/TOTAL`).
fn update_of(screen: &str) -> Option<usize> {
    let rest = &screen[screen.find("│ update ")? + "│ update ".len()..];
    rest[..rest.find('/')?].trim().parse().ok()
}

/// The predicate named in the concepts panel title (`Concepts (Fig. 5.1) │ NAME [i/n]`).
fn predicate_of(screen: &str) -> Option<String> {
    let rest = &screen[screen.find("Concepts (Fig. 5.1) │ ")? + "Concepts (Fig. 5.1) │ ".len()..];
    Some(rest.split_whitespace().next()?.to_string())
}

fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

#[test]
fn tui_in_a_terminal_trains_switches_pauses_and_quits_with_a_checkpoint() {
    if !Path::new(TMUX).exists() {
        panic!("{TMUX} is needed for the end-to-end TUI test");
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("run");
    let exe = env!("CARGO_BIN_EXE_groundrl");
    let args = [
        "tui", "--config", "kangaroo", "--stage", "1", "--out", out.to_str().expect("utf-8 path"),
        "--set", "ppo.envs=2", "--set", "ppo.steps=32", "--set", "ppo.epochs=1", "--set", "ppo.minibatches=2",
        "--set", "stage1.total_steps=100000", "--set", "stage1.workers=1",
    ];
    let line = std::iter::once(exe).chain(args).map(shell_quote).collect::<Vec<_>>().join(" ");
    // The pane outlives the program so that its exit status can be read.
    let script = format!("unset NO_COLOR; {line}; echo EXITED:$?; sleep 600");
    let tmux = Tmux { socket: format!("groundrl-tui-test-{}", std::process::id()) };
    let started = tmux.cmd(&[
        "new-session", "-d", "-s", "ui", "-x", "160", "-y", "50", "-c", dir.path().to_str().expect("utf-8 path"),
        "sh", "-c", &script,
    ]);
    assert!(started.status.success(), "tmux: {}", String::from_utf8_lossy(&started.stderr));

    let s = tmux.wait_for("the first update", Duration::from_secs(180), |s| update_of(s).is_some_and(|u| u >= 1) || s.contains("EXITED:"));
    assert!(!s.contains("EXITED:"), "the UI ended early:\n{s}");
    assert!(s.contains("kangaroo stage 1"), "{s}");
    assert!(s.contains("Blending") && s.contains("Progress") && s.contains("Game"), "{s}");
    let first = predicate_of(&s).unwrap_or_else(|| panic!("no predicate shown:\n{s}"));

    tmux.keys("Right");
    let s = tmux.wait_for("another predicate", Duration::from_secs(10), |s| predicate_of(s).is_some_and(|p| p != first));
    let second = predicate_of(&s).expect("predicate");
    assert_ne!(first, second);

    tmux.keys("?");
    tmux.wait_for("the help", Duration::from_secs(10), |s| s.contains("reload the proxies"));
    tmux.keys("Escape");
    tmux.wait_for("the help to close", Duration::from_secs(10), |s| !s.contains("reload the proxies"));

    tmux.keys("p");
    let s = tmux.wait_for("paused", Duration::from_secs(60), |s| s.contains("PAUSED"));
    let paused_at = update_of(&s).expect("update");
    std::thread::sleep(Duration::from_secs(2));
    assert_eq!(update_of(&tmux.screen()), Some(paused_at), "training goes on while paused");

    tmux.keys("q");
    let s = tmux.wait_for("the program to exit", Duration::from_secs(120), |s| s.contains("EXITED:"));
    assert!(s.contains("EXITED:0"), "{s}");
    // The terminal is back to the shell's screen, with the run folder named.
    assert!(s.contains("run folder:"), "{s}");
    assert!(!s.contains("Concepts (Fig. 5.1)"), "the alternate screen was left: {s}");
    let ckpt = out.join("checkpoints/latest.safetensors");
    assert!(ckpt.exists(), "{} missing", ckpt.display());
    let metrics = std::fs::read_to_string(out.join("metrics.jsonl")).expect("metrics.jsonl");
    assert!(metrics.lines().count() >= paused_at, "{metrics}");
}
