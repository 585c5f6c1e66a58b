//! No build step: this script exists so that `[build-dependencies]` in Cargo.toml can ask for
//! the proc-macro features the Python extension turns on, and the main command, `--bin dpcs`,
//! the tests and the wheel share one build of every dependency.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
}
