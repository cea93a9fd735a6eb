//! Shared helpers for the integration tests: the test type environments and
//! the `# kind:` / `# env:` header lines of test program files.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use groundrl::logic::{ProgramKind, TypeEnv};

/// The logic types of the shipped Kangaroo config's object layout.
pub fn kangaroo_env() -> TypeEnv {
    groundrl::config::Config::builtin("kangaroo").unwrap().layout.type_env()
}

/// The logic types of the shipped Seaquest config's object layout.
pub fn seaquest_env() -> TypeEnv {
    groundrl::config::Config::builtin("seaquest").unwrap().layout.type_env()
}

/// The value of header comment `# {key}: value` in `source`, if present.
pub fn header<'a>(source: &'a str, key: &str) -> Option<&'a str> {
    let prefix = format!("# {key}:");
    source
        .lines()
        .take_while(|line| line.starts_with('#'))
        .find_map(|line| line.strip_prefix(prefix.as_str()))
        .map(str::trim)
}

/// The environment named by the `# env:` header (default: kangaroo).
pub fn env_of(source: &str) -> TypeEnv {
    match header(source, "env") {
        None | Some("kangaroo") => kangaroo_env(),
        Some("seaquest") => seaquest_env(),
        Some(other) => panic!("unknown test env '{other}'"),
    }
}

/// The program kind named by the `# kind:` header (default: ALE policy).
pub fn kind_of(source: &str) -> ProgramKind {
    match header(source, "kind") {
        None | Some("policy") => ProgramKind::ale_policy(),
        Some("blending") => ProgramKind::Blending,
        Some(other) => panic!("unknown program kind '{other}'"),
    }
}

/// The `.lp` files of `tests/{dir}`, sorted by name, with their text.
pub fn program_files(dir: &str) -> Vec<(String, String)> {
    let dir: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join(dir);
    let mut files: Vec<(String, String)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|entry| entry.expect("directory entry").path())
        .filter(|path| path.extension().is_some_and(|e| e == "lp"))
        .map(|path| {
            let name = path
                .file_name()
                .expect("file name")
                .to_string_lossy()
                .into_owned();
            let text = std::fs::read_to_string(&path).expect("readable program file");
            (name, text)
        })
        .collect();
    files.sort();
    files
}
