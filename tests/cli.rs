//! The `groundrl` binary: `--help` lists the subcommands; `logic check` reports programs and
//! fails with file:line:column on a bad rule file.

use std::process::Command;

fn groundrl(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_groundrl")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap();
    (out.status.success(), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

#[test]
fn help_lists_subcommands() {
    let (ok, out, _) = groundrl(&["--help"]);
    assert!(ok && out.contains("logic"), "{out}");
}

#[test]
fn logic_check_reports_the_configs_programs() {
    let (ok, out, err) = groundrl(&["logic", "check", "--config", "configs/kangaroo.yaml"]);
    assert!(ok, "{err}");
    assert!(out.contains("configs/rules/kangaroo/thesis/policy.lp: ok"), "{out}");
    assert!(out.contains("up_ladder() :- on_ladder(player, Ladder)  (6 groundings)"), "{out}");
    assert!(out.contains("close_by_throwncoconut(player, thrown_coconut)  extensional, 3 ground atoms"), "{out}");
    // The built-in config works from any folder.
    let (ok, out, _) = groundrl(&["logic", "check", "--config", "seaquest"]);
    assert!(ok && out.contains("neural_agent() :- close_by_enemy(player, Enemy)  (24 groundings)"), "{out}");
    // Given rule files instead of the config's.
    let (ok, out, _) = groundrl(&["logic", "check", "--config", "kangaroo", "configs/rules/kangaroo/blendrl/policy.lp", "configs/rules/kangaroo/blendrl/blending.lp"]);
    assert!(ok && out.contains("up_ladder() :- on_ladder(P, L), same_level_ladder(P, L)"), "{out}");
}

#[test]
fn logic_check_fails_with_the_position_of_the_first_error() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.lp");
    std::fs::write(&bad, "pred on_ladder(player, ladder).\nup_ladder() :- on_ladderr(player, Ladder)\n").unwrap();
    let (ok, _, err) = groundrl(&["logic", "check", "--config", "kangaroo", bad.to_str().unwrap()]);
    assert!(!ok);
    assert!(err.contains("bad.lp:2:16: unknown predicate 'on_ladderr'") && err.contains("did you mean 'on_ladder'"), "{err}");
    let (ok, _, err) = groundrl(&["logic", "check", "--config", "tests/invalid_configs/unknown_field.yaml"]);
    assert!(!ok && err.contains("unknown_field.yaml") && err.contains("learning_rate"), "{err}");
}

#[test]
fn objects_command_reproduces_ocatari_on_the_fixtures() {
    use std::io::{BufRead, Write};
    for (file, game, hud) in [("kangaroo_scripted_child", "kangaroo", true), ("seaquest_random_long_s4", "seaquest", false)] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/fixtures/objects/{file}.jsonl.gz"));
        let lines: Vec<serde_json::Value> = std::io::BufReader::new(flate2::read::GzDecoder::new(std::fs::File::open(path).unwrap()))
            .lines()
            .map(|l| serde_json::from_str(&l.unwrap()).unwrap())
            .skip(1)
            .collect();
        let input: String = lines.iter().map(|l| serde_json::json!({"kind": l["kind"], "ram": l["ram"]}).to_string() + "\n").collect();
        let mut args = vec!["objects", "--game", game];
        if hud {
            args.push("--hud");
        }
        let mut child = Command::new(env!("CARGO_BIN_EXE_groundrl")).args(&args).stdin(std::process::Stdio::piped()).stdout(std::process::Stdio::piped()).spawn().unwrap();
        // Feed stdin from another thread: the child's output would fill the pipe otherwise.
        let mut stdin = child.stdin.take().unwrap();
        let feeder = std::thread::spawn(move || stdin.write_all(input.as_bytes()).unwrap());
        let out = child.wait_with_output().unwrap();
        feeder.join().unwrap();
        assert!(out.status.success());
        let got: Vec<serde_json::Value> = String::from_utf8(out.stdout).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        assert_eq!(got.len(), lines.len());
        for (n, (g, want)) in got.iter().zip(&lines).enumerate() {
            let want = want["objects"].as_array().unwrap();
            let g = g["objects"].as_array().unwrap();
            assert_eq!(g.len(), if hud { want.len() } else { 42 });
            for (slot, (g, w)) in g.iter().zip(want).enumerate() {
                let expect = if w.is_null() {
                    serde_json::json!({"category": "NoObject"})
                } else {
                    serde_json::json!({"category": w[0], "x": w[1], "y": w[2], "w": w[3], "h": w[4], "orientation": w[5], "value": w[6]})
                };
                assert_eq!(g, &expect, "{file} step {n} slot {slot}");
            }
        }
    }
    // Bad input names the line.
    let mut child = Command::new(env!("CARGO_BIN_EXE_groundrl")).args(["objects", "--game", "kangaroo"]).stdin(std::process::Stdio::piped()).stderr(std::process::Stdio::piped()).spawn().unwrap();
    child.stdin.take().unwrap().write_all(b"{\"ram\": [1, 2]}\n").unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("stdin line 1: `ram` has 2 entries, expected 128"));
}

#[test]
fn bench_env_reports_json_with_both_speeds() {
    let (ok, out, err) = groundrl(&["bench", "env", "--game", "seaquest", "--steps", "200", "--workers", "1", "--envs", "2", "--frames", "--json"]);
    assert!(ok, "{err}");
    let last: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert!(last["steps_per_sec"].as_f64().unwrap() > 0.0 && last["raw_steps_per_sec"].as_f64().unwrap() > 0.0, "{last}");
    assert_eq!(last["frames"], true);
}

#[test]
fn a_broken_python_side_says_what_to_run() {
    let dir = tempfile::tempdir().unwrap();
    let run = |venv: &std::path::Path| {
        let out = Command::new(env!("CARGO_BIN_EXE_groundrl"))
            .args(["bench", "env", "--game", "kangaroo", "--steps", "10"])
            .env("GROUNDRL_VENV", venv)
            .output()
            .unwrap();
        assert!(!out.status.success());
        String::from_utf8_lossy(&out.stderr).to_string()
    };
    let err = run(&dir.path().join("missing"));
    assert!(err.contains("is not a Python 3.") && err.contains("pip install ale-py==0.12.1"), "{err}");
    // An environment without ale-py.
    let site = dir.path().join(format!("lib/python{}/site-packages", groundrl::provision::PYTHON_VERSION));
    std::fs::create_dir_all(&site).unwrap();
    let err = run(dir.path());
    assert!(err.contains("No module named 'ale_py'") && err.contains("bin/pip install ale-py==0.12.1"), "{err}");
}

#[test]
fn eval_json_reports_tables_5_4_fields() {
    // BlendRL's hand-crafted valuations, untrained, in the stage-1 setting with short episodes.
    let (ok, out, err) = groundrl(&[
        "eval", "--config", "kangaroo", "--valuation", "handcrafted", "--stage", "1", "--episodes", "3", "--envs", "2",
        "--seed", "5", "--set", "stage1.env.max_episode_steps=60", "--json",
    ]);
    assert!(ok, "{err}");
    let last = out.lines().last().unwrap_or_default();
    let v: serde_json::Value = serde_json::from_str(last).unwrap_or_else(|e| panic!("last line is not JSON ({e}): {out}"));
    assert_eq!(v["episodes"], 3);
    for key in ["return_mean", "return_std", "goals_mean", "goals_std", "logic_share", "length_mean"] {
        assert!(v[key].is_number(), "{key} missing: {last}");
    }
    assert_eq!(v["logic_share"], 1.0, "stage 1 acts with the logic policy alone");
    assert_eq!(v["length_mean"], 60.0, "every episode is cut at the cap: {last}");
    assert_eq!(v["per_episode"].as_array().map(Vec::len), Some(3));
    // Same seed, same evaluation.
    let (_, again, _) = groundrl(&[
        "eval", "--config", "kangaroo", "--valuation", "handcrafted", "--stage", "1", "--episodes", "3", "--envs", "2",
        "--seed", "5", "--set", "stage1.env.max_episode_steps=60", "--json",
    ]);
    assert_eq!(again.lines().last(), Some(last));
}

#[test]
fn train_and_eval_reject_bad_input_naming_it() {
    let (ok, _, err) = groundrl(&["train", "--config", "kangaroo", "--headless", "--set", "ppo.envs=0", "--out", "/nonexistent/x"]);
    assert!(!ok && err.contains("ppo.envs"), "{err}");
    let (ok, _, err) = groundrl(&["train", "--config", "kangaroo", "--headless", "--set", "ppo.nonsense=1", "--out", "/nonexistent/x"]);
    assert!(!ok && err.contains("ppo") && err.contains("nonsense"), "{err}");
    let (ok, _, err) = groundrl(&["train", "--config", "kangaroo", "--headless", "--set", "stage1.total_steps", "--out", "/nonexistent/x"]);
    assert!(!ok && err.contains("expected KEY=VALUE"), "{err}");
    let (ok, _, err) = groundrl(&["eval", "--run", "/nonexistent/run"]);
    assert!(!ok && err.contains("/nonexistent/run"), "{err}");
    let (ok, _, err) = groundrl(&["eval", "--config", "kangaroo", "--valuation", "magic"]);
    assert!(!ok && err.contains("unknown valuation 'magic'"), "{err}");
}

#[test]
fn proxies_serve_as_valuations_and_heatmaps_mark_the_ladders() {
    // The primitive proxies of the config used directly as valuations (the LLM rows of Table 5.4).
    let (ok, out, err) = groundrl(&[
        "eval", "--config", "kangaroo", "--valuation", "proxy", "--episodes", "2", "--envs", "2", "--workers", "1",
        "--set", "stage1.env.max_episode_steps=30", "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.lines().last().unwrap_or_default()).unwrap();
    assert_eq!(v["episodes"], 2);
    // BlendRL's on_ladder is 1 only within 4 points of a ladder's centre line: the heatmap shows
    // narrow columns through the three ladders of level 1, marked O.
    let (ok, out, err) = groundrl(&["heatmap", "--config", "kangaroo", "--valuation", "handcrafted", "--predicate", "on_ladder"]);
    assert!(ok, "{err}");
    assert!(out.starts_with("on_ladder (handcrafted)"), "{out}");
    assert_eq!(out.lines().filter(|l| l.starts_with('|')).map(|l| l.matches('O').count()).sum::<usize>(), 3, "{out}");
    let full = out.lines().filter(|l| l.contains('@')).count();
    assert!(full > 10, "{out}");
    assert!(out.lines().all(|l| l.matches('@').count() <= 4), "{out}");
    let (ok, _, err) = groundrl(&["heatmap", "--config", "kangaroo", "--valuation", "handcrafted", "--predicate", "nothing"]);
    assert!(!ok && err.contains("on_ladder"), "{err}");
}
