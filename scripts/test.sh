#!/usr/bin/env bash
# Every check CI runs: formatting, lints, the Rust tests (release: the validation runs are heavy)
# and the Python tests against a freshly built wheel.
set -euo pipefail
cd "$(dirname "$0")/.."
export OPENBLAS_NUM_THREADS=1
cargo fmt --all -- --check
python3 scripts/module_graph.py
cargo clippy --workspace --all-targets --release -- -D warnings
# The public docs build without a broken intra-doc link (a unit in brackets is written `\[m\]`
# in doc comments, or rustdoc reads it as a link to an item `m`).
RUSTDOCFLAGS="-D warnings" cargo doc --release --no-deps --workspace
# The full-disk tests mount a small tmpfs, which needs root: they are #[ignore]d (reported as
# ignored elsewhere) and run here whenever this script runs as root, as CI does.
if [ "$(id -u)" = 0 ]; then
  cargo test --workspace --release -- --include-ignored
else
  cargo test --workspace --release
fi
if [ -d python/tests ]; then
  # The run-log read-back tests drive target/release/dpcs, which `cargo test --release` has just
  # built for the CLI tests.
  python3 -m pip install -q --disable-pip-version-check --force-reinstall --no-deps .
  python3 -m pytest -q python/tests
  # Every shell and Python block of the README and docs/ runs as written (or as its marker
  # shortens it), so the guide cannot go stale.
  python3 scripts/check_docs.py
fi
# The README's results table and ranges against a full run of the paper example (its main
# command).
python3 scripts/check_readme_figures.py
