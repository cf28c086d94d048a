//! The structure study on simulated ARX logs of known (na, nb, nk): 50
//! seeded logs over na 1..6, nb 1..4, nk 0..5, 2000 samples, white
//! equation noise at 20 dB SNR (A y = B u(t − nk) + e, e scaled so that its
//! share of y has 1 % of the noise-free output's variance), the last 30 %
//! kept for validation.

use gpcmod::study::structure::{study, Data, Grid, StructureConfig};
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};

struct Log {
    na: usize,
    nb: usize,
    nk: usize,
    u: Vec<f64>,
    y: Vec<f64>,
}

/// A(q) from poles of radius 0.3..0.85: complex pairs while two or more
/// remain, then one real pole.
fn random_a(na: usize, rng: &mut rand_chacha::ChaCha8Rng) -> Vec<f64> {
    let mut a = vec![1.0];
    let mut left = na;
    let mul = |a: &[f64], f: &[f64]| {
        let mut out = vec![0.0; a.len() + f.len() - 1];
        for (i, x) in a.iter().enumerate() {
            for (j, z) in f.iter().enumerate() {
                out[i + j] += x * z;
            }
        }
        out
    };
    while left > 0 {
        let r: f64 = rng.random_range(0.3..0.85);
        if left >= 2 {
            let w: f64 = rng.random_range(0.3..2.5);
            a = mul(&a, &[1.0, -2.0 * r * w.cos(), r * r]);
            left -= 2;
        } else {
            let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            a = mul(&a, &[1.0, -sign * r]);
            left -= 1;
        }
    }
    a
}

fn arx_log(seed: u64) -> Log {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (na, nb, nk) = (
        1 + seed as usize % 6,
        1 + (seed as usize / 6) % 4,
        (seed as usize * 7) % 6,
    );
    let a = random_a(na, &mut rng);
    let b: Vec<f64> = (0..nb)
        .map(|_| {
            let m: f64 = rng.random_range(0.5..1.5);
            if rng.random_bool(0.5) {
                m
            } else {
                -m
            }
        })
        .collect();
    let n = 2000;
    let u: Vec<f64> = (0..n)
        .map(|_| if rng.random_bool(0.5) { 1.0 } else { -1.0 })
        .collect();
    let e: Vec<f64> = (0..n).map(|_| StandardNormal.sample(&mut rng)).collect();
    // y_clean = B/A u, v = 1/A e, each filtered from rest.
    let filter = |x: &dyn Fn(usize) -> f64| {
        let mut out = vec![0.0; n];
        for t in 0..n {
            let mut v = x(t);
            for i in 1..=na {
                if t >= i {
                    v -= a[i] * out[t - i];
                }
            }
            out[t] = v;
        }
        out
    };
    let clean = filter(&|t| {
        (0..nb)
            .filter(|j| t >= nk + j)
            .map(|j| b[j] * u[t - nk - j])
            .sum()
    });
    let noise = filter(&|t| e[t]);
    let var = |x: &[f64]| {
        let m = x.iter().sum::<f64>() / x.len() as f64;
        x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len() as f64
    };
    let scale = (var(&clean) / 100.0 / var(&noise)).sqrt();
    let y = clean
        .iter()
        .zip(&noise)
        .map(|(c, v)| c + scale * v)
        .collect();
    Log { na, nb, nk, u, y }
}

#[test]
fn the_parsimonious_validation_pick_finds_the_true_structure() {
    let cfg = StructureConfig {
        grid: Grid {
            na: (1, 8),
            nb: (1, 6),
            nk: (0, 6),
            diagonal: false,
        },
        ..StructureConfig::default()
    };
    let (mut structure_right, mut nk_right, mut delay_right) = (0, 0, 0);
    let logs = 50;
    for seed in 0..logs {
        let log = arx_log(seed);
        let split = 1400;
        let r = study(
            Data {
                u: &log.u[..split],
                y: &log.y[..split],
                origin: 0,
            },
            Some(Data {
                u: &log.u[split..],
                y: &log.y[split..],
                origin: split,
            }),
            &cfg,
        )
        .unwrap();
        let p = &r.structures[r.picks.parsimonious.unwrap()];
        let ok = (p.na, p.nb) == (log.na, log.nb);
        structure_right += usize::from(ok);
        nk_right += usize::from(p.nk == log.nk);
        delay_right += usize::from(r.delay_estimate == log.nk);
        if !ok || p.nk != log.nk {
            let best = &r.structures[r.picks.validation_one_step.unwrap()];
            eprintln!(
                "seed {seed}: true ({}, {}, {}), parsimonious {} one-step RMS {:.4}, best {} {:.4}, delay estimate {}",
                log.na, log.nb, log.nk, p.label(), p.validation.unwrap().one_step_rms, best.label(),
                best.validation.unwrap().one_step_rms, r.delay_estimate
            );
        }
    }
    eprintln!(
        "{logs} logs: (na, nb) right {structure_right}, nk right {nk_right}, delay estimate right {delay_right}"
    );
    assert!(
        structure_right * 100 >= 90 * logs as usize,
        "(na, nb) right in {structure_right} of {logs}"
    );
    assert!(
        nk_right * 100 >= 95 * logs as usize,
        "nk right in {nk_right} of {logs}"
    );
}

#[test]
fn bad_grids_and_short_data_are_refused_by_name() {
    let u = vec![1.0; 50];
    let y: Vec<f64> = (0..50).map(|k| (k % 7) as f64).collect();
    let d = Data {
        u: &u,
        y: &y,
        origin: 0,
    };
    let mut cfg = StructureConfig::default();
    cfg.grid.na = (3, 2);
    assert!(study(d, None, &cfg).unwrap_err().to_string().contains("na"));
    let mut cfg = StructureConfig::default();
    cfg.grid.nk = (0, 40);
    let e = study(d, None, &cfg).unwrap_err().to_string();
    assert!(e.contains("too short"), "{e}");
    let cfg = StructureConfig::default();
    let e = study(
        d,
        Some(Data {
            u: &u[..10],
            y: &y[..10],
            origin: 0,
        }),
        &cfg,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("validation"), "{e}");
    // A constant output has nothing to fit (here, in the validation data).
    let flat = vec![0.5; 50];
    let e = study(
        d,
        Some(Data {
            u: &u,
            y: &flat,
            origin: 0,
        }),
        &cfg,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("validation data") && e.contains("never changes"),
        "{e}"
    );
}

#[test]
fn the_rls_bank_and_aud_pick_alike_where_both_apply() {
    use gpcmod::study::order_study::{OpenLoopStudy, StudyConfig, StudyMethod};
    // Both run the na = nb orders at one delay: the logs with nk ≥ 1.
    let mut compared = 0usize;
    for seed in 0..50 {
        let log = arx_log(seed);
        if log.nk == 0 {
            continue;
        }
        let picks = |method| {
            let cfg = StudyConfig {
                n_min: 1,
                n_max: 8,
                delay: log.nk - 1,
                at: 2000,
                method,
                ..StudyConfig::default()
            };
            let mut s = OpenLoopStudy::new(cfg, Some(2000)).unwrap();
            for (y, u) in log.y.iter().zip(&log.u) {
                s.push(*y, *u).unwrap();
            }
            let r = s.finish().unwrap();
            (r.picks.aic, r.picks.bic, r.picks.fpe)
        };
        compared += 1;
        let (bank, aud) = (picks(StudyMethod::Bank), picks(StudyMethod::Aud));
        // AUD's lower orders are brought up to the last sample, so both
        // criteria see the same losses; near-ties (orders 2 and 3 of seed 25
        // are 0.03 apart in AIC) decide alike.
        assert_eq!(bank, aud, "seed {seed}: (AIC, BIC, FPE) picks differ");
    }
    assert_eq!(compared, 41);
}
