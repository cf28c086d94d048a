#!/usr/bin/env python3
"""Python peer for the open-loop order study benchmark (docs/performance.md).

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
import padasip as pa


def sample(k: int):
    u = 1.0 if (k * 2654435761) % 7 < 3 else -1.0
    y = np.sin(0.01 * k) + 0.3 * u
    return y, u


def study(data, n_max=20, forgetting=0.999):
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


def main():
    data = [sample(k) for k in range(2000)]
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        study(data)
        times.append(time.perf_counter() - t0)
    print(f"padasip FilterRLS, orders 1..20, 2000 samples: median {statistics.median(times) * 1e3:.1f} ms over {len(times)} runs")


if __name__ == "__main__":
    main()
