//! The ARX structure study (target: a 2000-sample log over na, nb 1..10
//! and nk 0..5 with validation ≤ 50 ms; the numpy `lstsq`-per-structure
//! peer is timed side by side by `tools/python_peer_bench.py --structure`).

use criterion::{criterion_group, criterion_main, Criterion};
use gpcmod::study::structure::{study, Data, Grid, StructureConfig};
use std::hint::black_box;

/// The peer script's signal: a third-order ARX under a random ±1 input
/// with a small random disturbance, both from one 64-bit LCG (the same
/// arithmetic in Python).
pub fn signal(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut state: u64 = 12345;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        state
    };
    let mut u = vec![0.0; n];
    let mut e = vec![0.0; n];
    for k in 0..n {
        u[k] = if (next() >> 60) & 1 == 1 { 1.0 } else { -1.0 };
        e[k] = ((next() >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.02;
    }
    let mut y = vec![0.0; n];
    for t in 3..n {
        y[t] = 1.5 * y[t - 1] - 0.7 * y[t - 2]
            + 0.1 * y[t - 3]
            + u[t - 1]
            + 0.5 * u[t - 2]
            + 0.2 * u[t - 3]
            + e[t];
    }
    (u, y)
}

fn grid_2000(c: &mut Criterion) {
    let (u, y) = signal(2000);
    let split = 1400;
    let cfg = StructureConfig {
        grid: Grid {
            na: (1, 10),
            nb: (1, 10),
            nk: (0, 5),
            diagonal: false,
        },
        ..StructureConfig::default()
    };
    c.bench_function("structure_grid_2000_na10_nb10_nk0_5_validated", |b| {
        b.iter(|| {
            study(
                Data {
                    u: &u[..split],
                    y: &y[..split],
                    origin: 0,
                },
                Some(Data {
                    u: &u[split..],
                    y: &y[split..],
                    origin: split,
                }),
                black_box(&cfg),
            )
            .unwrap()
        })
    });
}

criterion_group!(benches, grid_2000);
criterion_main!(benches);
