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
