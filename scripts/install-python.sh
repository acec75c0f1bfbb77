#!/usr/bin/env bash
# Builds the Python module `softbead` (crates/softbead-py, docs/PYTHON.md) and
# installs it, editable, into the repository's virtual environment .venv, with
# the pinned build and test tools from PyPI: maturin, numpy, pytest.
# Creates .venv if missing (on Debian, `python3 -m venv` needs the python3-venv
# package, installed with apt when missing). PYTHON picks the interpreter
# (default python3, 3.11 or later). Safe to run again: it rebuilds the module.
set -euo pipefail
cd "$(dirname "$0")/.."
python=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  if ! "$python" -m venv .venv >/dev/null 2>&1; then
    rm -rf .venv
    sudo=""; [ "$(id -u)" -eq 0 ] || sudo="sudo"
    echo "installing: python3-venv" >&2
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends python3-venv >/dev/null
    "$python" -m venv .venv
  fi
fi
.venv/bin/python -m pip install -q --disable-pip-version-check \
  maturin==1.16.0 numpy==2.4.6 pytest==9.2.0
# The same release build of the workspace that `cargo test --release` uses.
(cd crates/softbead-py && VIRTUAL_ENV="$PWD/../../.venv" PATH="$PWD/../../.venv/bin:$PATH" \
  maturin develop --release --quiet)
