#!/usr/bin/env bash
# Every test: the Rust tests (unit, integration incl. the FMUs loaded through
# the C ABI, doctests), then the FMUs checked with third-party tools — fmpy
# (validate, simulate, a plain fmpy-API master) and libcosim (libcosimpy) —
# installed from PyPI into .venv/; and clippy with warnings as errors.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test
cargo clippy --release --all-targets -- -D warnings
cargo build --release
if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
.venv/bin/pip install --quiet --disable-pip-version-check fmpy==0.3.32 libcosimpy==0.0.6
./target/release/gpcmod fmu build --out target/fmu
.venv/bin/python tools/fmu_check.py --gpcmod target/release/gpcmod --fmus target/fmu --work target/fmu-check
