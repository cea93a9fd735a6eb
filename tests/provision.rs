//! First use on a fresh machine: with an empty cache folder the Python side is provisioned (a
//! pinned virtualenv), and env workers started meanwhile still speak their protocol. Before the
//! fix, pip's output went to the workers' stdout, corrupted the protocol and hung the trainer.

use groundrl::config::Config;
use groundrl::env::vector::{VecEnv, Workers};
use groundrl::env::EnvSpec;
use groundrl::objects::Game;

#[test]
fn a_fresh_cache_is_provisioned_and_workers_keep_their_protocol() {
    let cache = tempfile::tempdir().unwrap();
    // The only test in this binary, so the variables affect no other test.
    std::env::set_var("GROUNDRL_CACHE", cache.path());
    std::env::remove_var("GROUNDRL_VENV");
    let config = Config::builtin("kangaroo").unwrap();
    let exe = std::path::PathBuf::from(env!("CARGO_BIN_EXE_groundrl"));
    let mut v = VecEnv::new(Game::Kangaroo, &EnvSpec::default(), &config.layout, &config.spec.objects, 2, 0, &Workers::Processes { count: 2, exe })
        .expect("workers start on a freshly provisioned Python side");
    v.reset().unwrap();
    for _ in 0..5 {
        v.step(&[3, 4]).unwrap();
    }
    let venv = std::fs::read_dir(cache.path()).unwrap().map(|e| e.unwrap().path()).find(|p| p.to_string_lossy().contains("venv-py")).expect("a virtualenv in the cache");
    assert!(venv.join(".groundrl-complete").is_file());
}
