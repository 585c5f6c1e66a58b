#!/usr/bin/env bash
# Installs what dpcs needs on a fresh Debian 12 machine (run as root): the system OpenBLAS and
# gfortran runtime that Clarabel's SDP cone links against, libzstd for the MCAP logs' chunks
# (12.9 s for all of them from a bare apt, measured), and, unless the argument is `build`,
# the Python build and test tools of requirements-dev.txt (maturin, pytest, numpy, pandas,
# pyarrow, dask, ray, …: 80 s to download and install into an empty environment, measured, and
# neither the Rust build nor the paper example needs them).
set -euo pipefail
what="${1:-all}"
case "$what" in
  build | all) ;;
  *)
    echo "usage: bash scripts/bootstrap.sh [build|all]  (build: system packages only; all, the default: and the Python tools)" >&2
    exit 2
    ;;
esac
if command -v apt-get >/dev/null 2>&1; then
  need=""
  for p in libopenblas-dev libgfortran-12-dev libzstd-dev pkg-config; do
    dpkg -s "$p" >/dev/null 2>&1 || need="$need $p"
  done
  if [ -n "$need" ]; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $need
  fi
fi
if [ "$what" = all ]; then
  python3 -m pip install -q --disable-pip-version-check -r "$(dirname "$0")/../requirements-dev.txt"
fi
