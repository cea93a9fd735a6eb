//! Provisioning of the Python side: a pinned virtualenv (ale-py, numpy) created on first use in
//! a cache folder, with visible progress, and reused afterwards. `GROUNDRL_VENV` points at an
//! existing environment instead; `GROUNDRL_CACHE` moves the cache folder.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

use crate::error::{Error, Result};

/// The packages the emulator bridge needs, pinned.
pub const PINS: &[&str] = &["ale-py==0.12.1", "numpy==1.26.4"];

/// The interpreter groundrl was built against (the virtualenv must match its version).
pub const BUILD_PYTHON: &str = env!("GROUNDRL_BUILD_PYTHON");
/// Its major.minor version.
pub const PYTHON_VERSION: &str = env!("GROUNDRL_BUILD_PYTHON_VERSION");

/// A ready Python environment.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PythonEnv {
    /// The environment's root folder.
    pub root: PathBuf,
    /// Its site-packages folder, added to the embedded interpreter's path.
    pub site_packages: PathBuf,
}

static PROVISION: Mutex<Option<PythonEnv>> = Mutex::new(None);

/// The environment to use: `GROUNDRL_VENV` if set, else the cached pinned virtualenv, created
/// now if missing (this runs `python -m venv` and `pip install`, a minute or two, once).
pub fn ensure() -> Result<PythonEnv> {
    let mut cached = PROVISION.lock().map_err(|_| Error::Invalid("provisioning lock poisoned".into()))?;
    if let Some(env) = cached.as_ref() {
        return Ok(env.clone());
    }
    let env = match std::env::var_os("GROUNDRL_VENV") {
        Some(dir) => existing(Path::new(&dir))?,
        None => cached_venv()?,
    };
    *cached = Some(env.clone());
    Ok(env)
}

fn site_packages(root: &Path) -> PathBuf {
    root.join("lib").join(format!("python{PYTHON_VERSION}")).join("site-packages")
}

fn existing(root: &Path) -> Result<PythonEnv> {
    let site = site_packages(root);
    if !site.is_dir() {
        return Err(Error::Python(format!(
            "GROUNDRL_VENV={} is not a Python {PYTHON_VERSION} environment (no {}); create one with `python{PYTHON_VERSION} -m venv DIR && DIR/bin/pip install {}`, or unset GROUNDRL_VENV to let groundrl provision its own",
            root.display(), site.display(), PINS.join(" ")
        )));
    }
    Ok(PythonEnv { root: root.to_path_buf(), site_packages: site })
}

/// The cache folder: `GROUNDRL_CACHE`, else `$XDG_CACHE_HOME/groundrl`, else `~/.cache/groundrl`.
pub fn cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("GROUNDRL_CACHE") {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_CACHE_HOME") {
        return PathBuf::from(d).join("groundrl");
    }
    let home = std::env::var_os("HOME").map(PathBuf::from).unwrap_or_else(std::env::temp_dir);
    home.join(".cache").join("groundrl")
}

fn cached_venv() -> Result<PythonEnv> {
    let name = format!("venv-py{PYTHON_VERSION}-{}", PINS.join("-").replace("==", ""));
    let root = cache_dir().join(name);
    let marker = root.join(".groundrl-complete");
    if marker.is_file() {
        return existing(&root);
    }
    tracing::info!("setting up the Python side once: a virtualenv with {} in {}", PINS.join(", "), root.display());
    let parent = root.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    let tmp = parent.join(format!(".tmp-{}-{}", std::process::id(), root.file_name().and_then(|n| n.to_str()).unwrap_or("venv")));
    let _ = std::fs::remove_dir_all(&tmp);
    run(Command::new(BUILD_PYTHON).args(["-m", "venv"]).arg(&tmp), &format!(
        "creating a virtualenv with {BUILD_PYTHON} failed; install Python {PYTHON_VERSION} with its venv module (Debian: apt-get install python3-venv), or set GROUNDRL_VENV to an environment with {}",
        PINS.join(" ")))?;
    tracing::info!("installing {} (progress below)", PINS.join(" "));
    run(Command::new(tmp.join("bin").join("python")).args(["-m", "pip", "install", "--disable-pip-version-check", "--progress-bar", "on"]).args(PINS), &format!(
        "pip could not install {}; check that PyPI is reachable, or set GROUNDRL_VENV to an environment that has them",
        PINS.join(" ")))?;
    std::fs::write(tmp.join(".groundrl-complete"), PINS.join("\n")).map_err(|e| Error::io(&tmp, e))?;
    if std::fs::rename(&tmp, &root).is_err() {
        // Another process finished first: use its environment.
        let _ = std::fs::remove_dir_all(&tmp);
        if !marker.is_file() {
            let _ = std::fs::remove_dir_all(&root);
            return Err(Error::Python(format!("could not move the new virtualenv into {}", root.display())));
        }
    }
    tracing::info!("Python side ready in {}", root.display());
    existing(&root)
}

fn run(cmd: &mut Command, what: &str) -> Result<()> {
    // Children write to our stderr so the user sees pip's progress; never to our stdout, which
    // may be a protocol pipe (env workers) or program output (`groundrl objects`).
    let status = cmd.stdout(std::io::stderr()).stderr(std::process::Stdio::inherit()).status();
    match status {
        Ok(s) if s.success() => Ok(()),
        Ok(s) => Err(Error::Python(format!("{what} (exit status {s})"))),
        Err(e) => Err(Error::Python(format!("{what} ({e})"))),
    }
}
