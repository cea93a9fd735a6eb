//! Game configs: the shipped ones load, every file in tests/valid_configs loads, and every file
//! in tests/invalid_configs fails with the message its first line expects (`# expect: …`),
//! naming the file.

use std::path::Path;

use groundrl::config::Config;
use groundrl::grounding::GroundProgram;

fn files(dir: &str, ext: &str) -> Vec<std::path::PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut v: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|e| e == ext)).collect();
    v.sort();
    v
}

#[test]
fn shipped_configs_load_from_disk_and_from_the_binary() {
    for game in ["kangaroo", "seaquest"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("configs/{game}.yaml"));
        let disk = Config::load(&path).unwrap();
        let builtin = Config::builtin(game).unwrap();
        assert_eq!(disk.spec, builtin.spec);
        assert_eq!(disk.layout.num_rows(), if game == "kangaroo" { 40 } else { 42 });
    }
    // Groundings of the thesis' programs: Kangaroo's three clauses range over the six ladders.
    let k = Config::builtin("kangaroo").unwrap();
    let g = GroundProgram::new(&k.policy, &k.layout);
    assert_eq!((0..3).map(|c| g.groundings(c)).collect::<Vec<_>>(), vec![6, 6, 6]);
    let g = GroundProgram::new(&k.blending, &k.layout);
    assert_eq!((0..3).map(|c| g.groundings(c)).collect::<Vec<_>>(), vec![4, 3, 1]);
    let s = Config::builtin("seaquest").unwrap();
    let g = GroundProgram::new(&s.blending, &s.layout);
    assert_eq!((0..5).map(|c| g.groundings(c)).collect::<Vec<_>>(), vec![24, 4, 4, 1, 1], "enemies = 12 sharks + 12 submarines");
    assert!(Config::builtin("pong").unwrap_err().to_string().contains("kangaroo, seaquest"));
}

#[test]
fn both_rule_sets_load_for_both_games() {
    for game in ["kangaroo", "seaquest"] {
        let base = Config::builtin(game).unwrap();
        for set in ["thesis", "blendrl"] {
            let mut spec = base.spec.clone();
            spec.programs.policy = format!("rules/{game}/{set}/policy.lp");
            spec.programs.blending = format!("rules/{game}/{set}/blending.lp");
            let c = Config::from_spec(game, spec, groundrl::config::Origin::Builtin).unwrap_or_else(|e| panic!("{game}/{set}: {e}"));
            assert!(!c.policy.clauses.is_empty() && !c.blending.clauses.is_empty());
        }
    }
}

#[test]
fn valid_configs_load() {
    let valid = files("tests/valid_configs", "yaml");
    assert!(valid.len() >= 2);
    for path in valid {
        Config::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    }
}

#[test]
fn invalid_configs_fail_with_their_message() {
    let invalid = files("tests/invalid_configs", "yaml");
    assert!(invalid.len() >= 10);
    for path in invalid {
        let text = std::fs::read_to_string(&path).unwrap();
        let expect = text.lines().next().and_then(|l| l.strip_prefix("# expect: ")).unwrap_or_else(|| panic!("{} lacks '# expect:'", path.display()));
        let err = match Config::load(&path) {
            Ok(_) => panic!("{} loaded, but should fail with '{expect}'", path.display()),
            Err(e) => e.to_string(),
        };
        assert!(err.contains(expect), "{}:\n  expected '{expect}'\n  got      '{err}'", path.display());
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        assert!(err.contains(&name) || err.contains(".lp:"), "{name}: the error names no file: {err}");
    }
}
