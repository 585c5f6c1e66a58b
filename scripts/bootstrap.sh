#!/usr/bin/env bash
# Installs what dpcs needs on a fresh Debian 12 machine (run as root): the system OpenBLAS and
# gfortran runtime that Clarabel's SDP cone links against, and the Python build/test tools.
set -euo pipefail
if command -v apt-get >/dev/null 2>&1; then
  need=""
  for p in libopenblas-dev libgfortran-12-dev pkg-config; do
    dpkg -s "$p" >/dev/null 2>&1 || need="$need $p"
  done
  if [ -n "$need" ]; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $need
  fi
fi
python3 -m pip install -q --disable-pip-version-check -r requirements-dev.txt
