#!/usr/bin/env bash
# Every test: the Rust tests (unit, integration incl. the FMUs loaded through
# the C ABI, doctests) and clippy with warnings as errors; then the FMUs as
# shipped (FMI 2 and FMI 3, the library linked against glibc 2.17 by
# tools/build-fmus.sh) checked with third-party tools installed from PyPI
# into .venv/: fmpy (validate, simulate, FMI 2 and FMI 3 masters),
# fmu-manipulation-toolbox (fmutool -check), libcosimpy (hand-wired and
# from SSP packages), and the glibc floor of every packaged binary.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test
cargo clippy --release --all-targets -- -D warnings
cargo build --release
if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
.venv/bin/pip install --quiet --disable-pip-version-check fmpy==0.3.32 libcosimpy==0.0.6 \
    fmu-manipulation-toolbox==2.0
bash tools/build-fmus.sh target/fmu
.venv/bin/python tools/fmu_check.py --gpcmod target/release/gpcmod --fmus target/fmu --work target/fmu-check
