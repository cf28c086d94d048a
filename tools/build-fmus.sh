#!/usr/bin/env bash
# The FMUs as shipped: the shared library linked against glibc 2.17 (zig's
# glibc stubs through cargo-zigbuild, so it loads on RHEL 7/8/9, Ubuntu
# 18.04+ and every newer Linux), packaged by `gpcmod fmu build`.
#
#   bash tools/build-fmus.sh [OUT_DIR]      # default target/fmu
#
# Installs cargo-zigbuild and ziglang from PyPI into .venv/ if missing.
# The plain `cargo build --release && gpcmod fmu build` path still works
# for development; its binary needs this machine's glibc.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-target/fmu}"
glibc_floor="2.17"
target="x86_64-unknown-linux-gnu"
if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
.venv/bin/pip install --quiet --disable-pip-version-check cargo-zigbuild==0.24.1 ziglang==0.17.1
# cargo-zigbuild finds zig through `python3 -m ziglang` in .venv.
PATH="$PWD/.venv/bin:$PATH" cargo zigbuild --release --lib --target "$target.$glibc_floor"
cargo build --release --bin gpcmod
./target/release/gpcmod fmu build --out "$out" --library "target/$target/release/libgpcmod.so"
