//! AUD and the nested square-root recursion against the RLS bank (target:
//! AUD over orders 1..12 ≤ 1.5× one RLS step of dimension 25; report all
//! three for n_max = 4, 8, 12, 16, 20).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use gpcmod::estimate::aud::Aud;
use gpcmod::estimate::nested_qr::NestedRls;
use gpcmod::estimate::order_criteria::RlsBank;
use gpcmod::estimate::rls::{Rls, RlsConfig};
use std::hint::black_box;

/// A bounded, persistently exciting test signal pair.
fn sample(k: u64) -> (f64, f64) {
    let u = if (k * 2654435761) % 7 < 3 { 1.0 } else { -1.0 };
    let y = (0.01 * k as f64).sin() + 0.3 * u;
    (y, u)
}

fn one_rls_step(c: &mut Criterion) {
    // Order 12 has 24 parameters; order 12.5 does not exist, so dimension 25
    // is bracketed by orders 12 (24) and 13 (26).
    for order in [12usize, 13] {
        let mut rls = Rls::new(RlsConfig {
            order,
            forgetting: 0.999,
            gamma: 0.999,
            max_trace: 1e12,
            ..Default::default()
        })
        .unwrap();
        let mut k = 0;
        c.bench_function(&format!("rls_step_dim{}", 2 * order), |b| {
            b.iter(|| {
                k += 1;
                let (y, u) = sample(k);
                rls.update(black_box(y), u).unwrap()
            })
        });
    }
}

fn aud_vs_bank(c: &mut Criterion) {
    let mut g = c.benchmark_group("order_selection");
    for n in [4usize, 8, 12, 16, 20] {
        let mut aud = Aud::new(n, 0.999, 100.0).unwrap();
        let mut bank = RlsBank::new(1, n, 0.999, 100.0).unwrap();
        let mut nested = NestedRls::new(n, 0.999, 100.0).unwrap();
        let mut k = 0;
        g.bench_with_input(BenchmarkId::new("aud", n), &n, |b, _| {
            b.iter(|| {
                k += 1;
                let (y, u) = sample(k);
                aud.update(black_box(y), u).unwrap()
            })
        });
        g.bench_with_input(BenchmarkId::new("rls_bank", n), &n, |b, _| {
            b.iter(|| {
                k += 1;
                let (y, u) = sample(k);
                bank.update(black_box(y), u).unwrap()
            })
        });
        g.bench_with_input(BenchmarkId::new("nested_rls", n), &n, |b, _| {
            b.iter(|| {
                k += 1;
                let (y, u) = sample(k);
                nested.update(black_box(y), u).unwrap()
            })
        });
    }
    g.finish();
}

fn open_loop_study(c: &mut Criterion) {
    use gpcmod::study::order_study::{OpenLoopStudy, StudyConfig, StudyMethod};
    // The reference case: orders 1..20, 2000 samples (targets: 10 ms bank, 3 ms AUD).
    let data: Vec<(f64, f64)> = (0..2000u64).map(sample).collect();
    for (name, method) in [
        ("open_loop_study_2000x20_bank", StudyMethod::Bank),
        ("open_loop_study_2000x20_aud", StudyMethod::Aud),
    ] {
        let cfg = StudyConfig {
            n_min: 1,
            n_max: 20,
            at: 2000,
            forgetting: 0.999,
            method,
            ..StudyConfig::default()
        };
        c.bench_function(name, |b| {
            b.iter(|| {
                let mut s = OpenLoopStudy::new(cfg, Some(data.len())).unwrap();
                for &(y, u) in &data {
                    s.push(y, u).unwrap();
                }
                black_box(s.finish().unwrap())
            })
        });
    }
}

criterion_group!(benches, one_rls_step, aud_vs_bank, open_loop_study);
criterion_main!(benches);
