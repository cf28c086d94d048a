//! GPC against hand-checkable numbers and against a brute-force solve of the
//! same least-squares problem; RST form and closed-loop poles.

use approx::assert_relative_eq;
use faer::linalg::solvers::Solve;
use faer::Mat;
use gpcmod::control::diophantine::{a_tilde, recurse};
use gpcmod::control::gpc::{Gpc, GpcConfig, Observer};
use gpcmod::control::poles::{closed_loop_poles, closed_loop_polynomial, gpc_rst, poly_mul, roots};

/// Diophantine recursion outputs (E_j from the g's is implicit) for j = 1..n2.
fn dioph(a: &[f64], b: &[f64], n2: usize) -> (Vec<f64>, Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let mut at = vec![0.0; a.len() + 2];
    a_tilde(a, &mut at);
    let (mut f, mut h) = (vec![0.0; a.len() + 1], vec![0.0; b.len() - 1]);
    let (mut g, mut fs, mut hs) = (vec![], vec![], vec![]);
    recurse(&at, b, n2, &mut f, &mut h, |_, gj, fj, hj| {
        g.push(gj);
        fs.push(fj.to_vec());
        hs.push(hj.to_vec());
    });
    (g, fs, hs)
}

#[test]
fn first_order_example_by_hand() {
    // A = 1 − 0.8q⁻¹, B = 0.4. Ã = 1 − 1.8q⁻¹ + 0.8q⁻².
    // F₁ = [1.8, −0.8], F₂ = [2.44, −1.44], F₃ = [2.952, −1.952], F₄ = [3.3616, −2.3616];
    // step response 0.4, 0.72, 0.976, 1.1808 (= 0.4 Σ 0.8ⁱ).
    let (g, fs, _) = dioph(&[-0.8], &[0.4], 4);
    for (gj, e) in g.iter().zip([0.4, 0.72, 0.976, 1.1808]) {
        assert_relative_eq!(*gj, e, epsilon = 1e-12);
    }
    for (fj, e) in fs.iter().zip([
        [1.8, -0.8],
        [2.44, -1.44],
        [2.952, -1.952],
        [3.3616, -2.3616],
    ]) {
        assert_relative_eq!(fj[0], e[0], epsilon = 1e-12);
        assert_relative_eq!(fj[1], e[1], epsilon = 1e-12);
    }
}

/// E_j from the definition: the first j coefficients of 1/Ã.
fn e_poly(at: &[f64], j: usize) -> Vec<f64> {
    let mut e = vec![0.0; j];
    for i in 0..j {
        let mut s = if i == 0 { 1.0 } else { 0.0 };
        for k in 1..=i.min(at.len() - 1) {
            s -= at[k] * e[i - k];
        }
        e[i] = s;
    }
    e
}

#[test]
fn recursion_satisfies_the_diophantine_identity() {
    // 1 = E_j Ã + q^{−j} F_j and G_j = E_j B for a second-order model with two b's.
    let (a, b) = ([-1.5, 0.7], [0.1, 0.05]);
    let mut at = vec![0.0; 4];
    a_tilde(&a, &mut at);
    let (g, fs, hs) = dioph(&a, &b, 8);
    for j in 1..=8 {
        let e = e_poly(&at, j);
        let ea = poly_mul(&e, &at);
        for (i, c) in ea.iter().enumerate() {
            let rhs = if i == 0 { 1.0 } else { 0.0 }
                - if i >= j && i - j < fs[j - 1].len() {
                    fs[j - 1][i - j]
                } else {
                    0.0
                };
            assert_relative_eq!(*c, rhs, epsilon = 1e-12);
        }
        let gj = poly_mul(&e, &b);
        for i in 0..j {
            assert_relative_eq!(gj[i], g[i], epsilon = 1e-12);
        }
        for (m, hm) in hs[j - 1].iter().enumerate() {
            assert_relative_eq!(gj.get(j + m).copied().unwrap_or(0.0), *hm, epsilon = 1e-12);
        }
    }
}

/// Builds G and f explicitly by simulating the model, then solves
/// (GᵀG + λI) Δu = Gᵀ(w − f) with faer.
fn brute_force(
    a: &[f64],
    b: &[f64],
    cfg: GpcConfig,
    y_past: &[f64],
    du_past: &[f64],
    w: &[f64],
) -> (f64, Vec<f64>) {
    let (na, nb) = (a.len(), b.len());
    // Simulate Ã y = B Δu(t−1) forward from the past with a given future Δu plan.
    let predict = |plan: &[f64]| -> Vec<f64> {
        let mut at = vec![0.0; na + 2];
        a_tilde(a, &mut at);
        let mut ys: Vec<f64> = y_past[..na + 1].iter().rev().cloned().collect(); // oldest first
        let mut dus: Vec<f64> = du_past[..nb.saturating_sub(1)]
            .iter()
            .rev()
            .cloned()
            .collect();
        dus.extend(plan.iter());
        let mut out = vec![];
        let base = nb.saturating_sub(1);
        for j in 1..=cfg.n2 {
            let mut yj = 0.0;
            for i in 1..at.len() {
                yj -= at[i] * ys[ys.len() - i];
            }
            for (i, bi) in b.iter().enumerate() {
                // Δu(t + j − 1 − i)
                let idx = base as isize + j as isize - 1 - i as isize;
                yj += bi
                    * if idx >= 0 && (idx as usize) < dus.len() {
                        dus[idx as usize]
                    } else {
                        0.0
                    };
            }
            ys.push(yj);
            out.push(yj);
        }
        out
    };
    let zero = vec![0.0; cfg.n2];
    let f = predict(&zero);
    let rows: Vec<usize> = (cfg.n1..=cfg.n2).collect();
    let gm = Mat::from_fn(rows.len(), cfg.nu, |i, k| {
        let mut plan = zero.clone();
        plan[k] = 1.0;
        predict(&plan)[rows[i] - 1] - f[rows[i] - 1]
    });
    let m = Mat::from_fn(cfg.nu, cfg.nu, |p, q| {
        (0..rows.len())
            .map(|i| gm[(i, p)] * gm[(i, q)])
            .sum::<f64>()
            + if p == q { cfg.lambda } else { 0.0 }
    });
    let r = Mat::from_fn(cfg.nu, 1, |p, _| {
        (0..rows.len())
            .map(|i| gm[(i, p)] * (w[rows[i] - 1] - f[rows[i] - 1]))
            .sum::<f64>()
    });
    let x = m.partial_piv_lu().solve(&r);
    (x[(0, 0)], f)
}

#[test]
fn control_law_equals_a_brute_force_least_squares_solve() {
    let (a, b) = ([-2.2, 1.6, -0.38], [0.02, 0.05, 0.01]);
    let y_past = [0.3, 0.25, 0.1, -0.05];
    let du_past = [0.4, -0.2, 0.1];
    let w: Vec<f64> = (0..40).map(|j| 1.0 + 0.01 * j as f64).collect();
    for (n1, n2, nu, lambda) in [
        (1, 10, 1, 0.1),
        (1, 20, 3, 0.01),
        (3, 15, 2, 1.0),
        (2, 30, 10, 0.5),
    ] {
        let cfg = GpcConfig {
            n1,
            n2,
            nu,
            lambda,
            ..GpcConfig::default()
        };
        let mut gpc = Gpc::new(cfg, 3, 3).unwrap();
        let step = gpc.compute(&a, &b, &y_past, &du_past, &w).unwrap();
        let (du, f) = brute_force(&a, &b, cfg, &y_past, &du_past, &w);
        assert_relative_eq!(step.du, du, max_relative = 1e-9, epsilon = 1e-12);
        for (x, y) in gpc.free_response().iter().zip(&f) {
            assert_relative_eq!(x, y, max_relative = 1e-10, epsilon = 1e-12);
        }
    }
}

#[test]
fn rst_form_reproduces_the_control_law() {
    // R Δu(t) = Σ k_j w(t+j) − S y(t) must give the same Δu as compute().
    let (a, b) = ([-1.7, 0.72], [0.1, 0.04]);
    let cfg = GpcConfig {
        n1: 1,
        n2: 12,
        nu: 2,
        lambda: 0.2,
        ..GpcConfig::default()
    };
    let y_past = [0.5, 0.45, 0.3];
    let du_past = [0.2];
    let w = vec![1.0; 12];
    let mut gpc = Gpc::new(cfg, 2, 2).unwrap();
    let du = gpc.compute(&a, &b, &y_past, &du_past, &w).unwrap().du;
    let rst = gpc_rst(&a, &b, &cfg).unwrap();
    let rhs: f64 = rst.k.iter().sum::<f64>() * 1.0
        - rst.s.iter().zip(&y_past).map(|(s, y)| s * y).sum::<f64>()
        - rst.r[1..]
            .iter()
            .zip(&du_past)
            .map(|(r, d)| r * d)
            .sum::<f64>();
    assert_relative_eq!(du, rhs, max_relative = 1e-10);
    // No offset: S(1) = Σ k_j.
    assert_relative_eq!(
        rst.s.iter().sum::<f64>(),
        rst.k.iter().sum::<f64>(),
        max_relative = 1e-10
    );
}

#[test]
fn closed_loop_poles_of_a_first_order_mean_level_loop() {
    // A = 1 − 0.8q⁻¹, B = 0.4, N2 = 1, Nu = 1, λ = 0: one-step deadbeat → P_cl = 1
    // (all poles at the origin): GPC with N2 = 1 and λ = 0 is minimum variance.
    let cfg = GpcConfig {
        n1: 1,
        n2: 1,
        nu: 1,
        lambda: 0.0,
        ..GpcConfig::default()
    };
    let rst = gpc_rst(&[-0.8], &[0.4], &cfg).unwrap();
    let p = closed_loop_polynomial(&[-0.8], &[0.4], &rst);
    assert_relative_eq!(p[0], 1.0, epsilon = 1e-12);
    for c in &p[1..] {
        assert!(c.abs() < 1e-12, "{p:?}");
    }
    // With λ > 0 the pole moves inside the unit circle, away from the origin.
    let poles = closed_loop_poles(
        &[-0.8],
        &[0.4],
        &GpcConfig { lambda: 0.1, ..cfg },
        &[-0.8],
        &[0.4],
    )
    .unwrap();
    assert!(poles.iter().all(|p| p.modulus < 1.0) && poles[0].modulus > 0.01);
}

#[test]
fn roots_of_a_known_polynomial() {
    // (1 − 0.5q⁻¹)(1 + 0.25q⁻²): roots 0.5 and ±0.5i.
    let p = poly_mul(&[1.0, -0.5], &[1.0, 0.0, 0.25]);
    let mut r: Vec<f64> = roots(&p).unwrap().iter().map(|z| z.norm()).collect();
    r.sort_by(f64::total_cmp);
    for m in r {
        assert_relative_eq!(m, 0.5, epsilon = 1e-12);
    }
}

#[test]
fn bad_configuration_is_rejected_by_name() {
    let err = |c: GpcConfig| c.validate().unwrap_err().to_string();
    assert!(err(GpcConfig {
        n1: 5,
        n2: 4,
        ..Default::default()
    })
    .contains("gpc.n2"));
    assert!(err(GpcConfig {
        n1: 0,
        ..Default::default()
    })
    .contains("gpc.n1"));
    assert!(err(GpcConfig {
        nu: 11,
        n2: 10,
        ..Default::default()
    })
    .contains("gpc.nu"));
    assert!(err(GpcConfig {
        lambda: -1.0,
        ..Default::default()
    })
    .contains("gpc.lambda"));
    assert!(err(GpcConfig {
        lambda: f64::NAN,
        ..Default::default()
    })
    .contains("gpc.lambda"));
}

/// y and Δu generated by the model itself from rest: every observer T then
/// predicts the same free response (the filtered past is consistent with
/// the model, and y = T·y_f exactly).
#[test]
fn observer_leaves_the_free_response_of_consistent_data_unchanged() {
    let (a, b) = ([-1.7, 0.72], [0.1, 0.04]);
    let n = 60;
    let du: Vec<f64> = (0..n)
        .map(|t| ((t * 7919) % 13) as f64 / 13.0 - 0.5)
        .collect();
    // y(t) = −a₁y(t−1) − a₂y(t−2) + b₀u(t−1) + b₁u(t−2).
    let mut u = vec![0.0; n];
    let mut y = vec![0.0; n];
    for t in 0..n {
        u[t] = du[t] + if t > 0 { u[t - 1] } else { 0.0 };
        let at = |v: &[f64], k: usize| if t >= k { v[t - k] } else { 0.0 };
        y[t] = -a[0] * at(&y, 1) - a[1] * at(&y, 2) + b[0] * at(&u, 1) + b[1] * at(&u, 2);
    }
    let w = vec![1.0; 25];
    let plain = GpcConfig {
        n2: 25,
        nu: 2,
        ..GpcConfig::default()
    };
    let newest_first = |v: &[f64], last: usize, len: usize| -> Vec<f64> {
        (0..len)
            .map(|i| if last >= i { v[last - i] } else { 0.0 })
            .collect()
    };
    let t_now = n - 1;
    let mut gpc = Gpc::new(plain, 2, 2).unwrap();
    let reference = gpc
        .compute(
            &a,
            &b,
            &newest_first(&y, t_now, 3),
            &newest_first(&du, t_now - 1, 1),
            &w,
        )
        .unwrap();
    let reference_free = gpc.free_response().to_vec();
    for (t_pole, t_degree) in [(0.5, 1), (0.8, 2), (0.95, 4)] {
        let cfg = GpcConfig {
            t_pole,
            t_degree,
            ..plain
        };
        let observer = Observer::of(&cfg);
        let filter = |x: &[f64]| {
            let mut past = vec![0.0; 8];
            let mut out = vec![];
            for v in x {
                let f = observer.filter(*v, &past);
                past.rotate_right(1);
                past[0] = f;
                out.push(f);
            }
            out
        };
        let (yf, duf) = (filter(&y), filter(&du));
        let mut gpc = Gpc::new(cfg, 2, 2).unwrap();
        let step = gpc
            .compute(
                &a,
                &b,
                &newest_first(&yf, t_now, 4),
                &newest_first(&duf, t_now - 1, 4),
                &w,
            )
            .unwrap();
        for (x, r) in gpc.free_response().iter().zip(&reference_free) {
            assert_relative_eq!(x, r, max_relative = 1e-9, epsilon = 1e-12);
        }
        assert_relative_eq!(step.du, reference.du, max_relative = 1e-9);
    }
}

/// A measurement spike the model cannot predict moves Δu less through the
/// observer: 1/T spreads it over time.
#[test]
fn observer_softens_the_answer_to_an_unpredicted_spike() {
    let (a, b) = ([-0.9], [0.1]);
    let w = vec![0.0; 30];
    let spike_du = |t_pole: f64| {
        let cfg = GpcConfig {
            t_pole,
            ..GpcConfig::default()
        };
        let observer = Observer::of(&cfg);
        let yf = observer.filter(1.0, &[0.0; 4]);
        let mut gpc = Gpc::new(cfg, 1, 1).unwrap();
        gpc.compute(&a, &b, &[yf, 0.0, 0.0, 0.0], &[0.0; 4], &w)
            .unwrap()
            .du
    };
    let (plain, observed) = (spike_du(0.0), spike_du(0.8));
    assert!(plain < 0.0 && observed < 0.0);
    assert!(
        observed.abs() < 0.5 * plain.abs(),
        "{observed} against {plain}"
    );
}
