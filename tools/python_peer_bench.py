#!/usr/bin/env python3
"""Python peers of two benchmarks (docs/performance.md).

--structure: the ARX structure grid the arxstruc way, one numpy `lstsq` per
structure (na, nb 1..10, nk 0..5: 600 structures) on 1400 samples, each
with its one-step validation loss on the last 600, against
`gpcmod replay --orders 1..1 --na 1..10 --nb 1..10 --delays 0..5` on the
same log timed as a whole command (reading the CSV, a one-order RLS study,
the grid with one-step and simulation validation, the residual tests and
every output file), both in this run, with the ratio. The signal is the
one of `benches/structure.rs`.

Without --structure:
Runs padasip's RLS filter (FilterRLS, mu = forgetting factor) for every order
1..20 on the same 2000 samples as `cargo bench --bench order_selection --
open_loop` (the same synthetic signal), accumulating the a-priori prediction
error J per order, and prints the median wall time of several runs.

Usage (from the repository root):
    python3 -m venv .venv && .venv/bin/pip install padasip numpy
    .venv/bin/python tools/python_peer_bench.py
"""
import statistics
import time

import numpy as np


def sample(k: int):
    u = 1.0 if (k * 2654435761) % 7 < 3 else -1.0
    y = np.sin(0.01 * k) + 0.3 * u
    return y, u


def study(data, n_max=20, forgetting=0.999):
    import padasip as pa
    ys = np.array([d[0] for d in data])
    us = np.array([d[1] for d in data])
    costs = []
    for n in range(1, n_max + 1):
        f = pa.filters.FilterRLS(2 * n, mu=forgetting, eps=0.001, w="zeros")
        # Regressor [-y(t-1)..-y(t-n), u(t-1)..u(t-n)], as the Rust RLS bank.
        yh = np.zeros(n)
        uh = np.zeros(n)
        j = 0.0
        for t in range(len(ys)):
            phi = np.concatenate((yh, uh))
            yhat = f.predict(phi)
            e = ys[t] - yhat
            j += e * e
            f.adapt(ys[t], phi)
            yh = np.roll(yh, 1)
            yh[0] = -ys[t]
            uh = np.roll(uh, 1)
            uh[0] = us[t]
        costs.append(j)
    return costs


def structure_signal(n):
    mask = (1 << 64) - 1
    state = 12345
    u, e = np.zeros(n), np.zeros(n)
    for k in range(n):
        state = (state * 6364136223846793005 + 1442695040888963407) & mask
        u[k] = 1.0 if (state >> 60) & 1 else -1.0
        state = (state * 6364136223846793005 + 1442695040888963407) & mask
        e[k] = ((state >> 11) / float(1 << 53) - 0.5) * 0.02
    y = np.zeros(n)
    for t in range(3, n):
        y[t] = (1.5 * y[t - 1] - 0.7 * y[t - 2] + 0.1 * y[t - 3] + u[t - 1] + 0.5 * u[t - 2]
                + 0.2 * u[t - 3] + e[t])
    return u, y


def arxstruc(u, y, split, na_max=10, nb_max=10, nk_max=5):
    t0 = max(na_max, nk_max + nb_max - 1)
    losses = {}
    for na in range(1, na_max + 1):
        for nb in range(1, nb_max + 1):
            for nk in range(0, nk_max + 1):
                def phi(lo, hi):
                    cols = [y[lo - i:hi - i] for i in range(1, na + 1)]
                    cols += [u[lo - nk - j:hi - nk - j] for j in range(nb)]
                    return np.column_stack(cols)
                theta = np.linalg.lstsq(phi(t0, split), y[t0:split], rcond=None)[0]
                e = y[split + t0:] - phi(split + t0, len(y)) @ theta
                losses[(na, nb, nk)] = float(e @ e)
    return losses


def structure_bench(gpcmod, runs):
    import os
    import subprocess
    import tempfile
    u, y = structure_signal(2000)
    numpy_times = []
    for _ in range(runs):
        t = time.perf_counter()
        arxstruc(u, y, 1400)
        numpy_times.append(time.perf_counter() - t)
    with tempfile.TemporaryDirectory() as d:
        log = os.path.join(d, "log.csv")
        with open(log, "w") as f:
            f.write("t,u,y\n")
            for k in range(2000):
                f.write(f"{k * 0.01!r},{float(u[k])!r},{float(y[k])!r}\n")
        cmd = [gpcmod, "replay", log, "--orders", "1..1", "--na", "1..10", "--nb", "1..10",
               "--delays", "0..5", "--out", os.path.join(d, "out"), "--quiet"]
        subprocess.run(cmd, check=True)
        rust_times = []
        for _ in range(runs):
            t = time.perf_counter()
            subprocess.run(cmd, check=True)
            rust_times.append(time.perf_counter() - t)
    py, rs = statistics.median(numpy_times), statistics.median(rust_times)
    print(f"numpy lstsq per structure, 600 structures, 2000 samples: median {py * 1e3:.1f} ms over {runs} runs")
    print(f"gpcmod replay (whole command, the same grid):            median {rs * 1e3:.1f} ms over {runs} runs")
    print(f"ratio numpy / gpcmod: {py / rs:.1f}x")


def main():
    import argparse
    ap = argparse.ArgumentParser()
    ap.add_argument("--structure", action="store_true")
    ap.add_argument("--gpcmod", default="target/release/gpcmod")
    ap.add_argument("--runs", type=int, default=10)
    a = ap.parse_args()
    if a.structure:
        structure_bench(a.gpcmod, a.runs)
        return
    data = [sample(k) for k in range(2000)]
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        study(data)
        times.append(time.perf_counter() - t0)
    print(f"padasip FilterRLS, orders 1..20, 2000 samples: median {statistics.median(times) * 1e3:.1f} ms over {len(times)} runs")


if __name__ == "__main__":
    main()
