//! Embeds the path of libpython in the binaries (rpath), so the emulator bridge finds the
//! interpreter it was built against without LD_LIBRARY_PATH, and records that interpreter so the
//! provisioned virtualenv uses the same Python version.
fn main() {
    pyo3_build_config::add_libpython_rpath_link_args();
    let config = pyo3_build_config::get();
    if let Some(exe) = config.executable() {
        println!("cargo:rustc-env=GROUNDRL_BUILD_PYTHON={exe}");
    } else {
        println!("cargo:rustc-env=GROUNDRL_BUILD_PYTHON=python3");
    }
    println!("cargo:rustc-env=GROUNDRL_BUILD_PYTHON_VERSION={}.{}", config.version().major, config.version().minor);
    println!("cargo:rerun-if-changed=build.rs");
}
