//! Exact sampling against analytic models, through one harness: every case
//! gives A, B and the closed-form Φ(h), Γ(h).
#![allow(clippy::needless_range_loop)]

use approx::assert_relative_eq;
use faer::Mat;
use gpcmod::discrete::{expm, poly_from_roots, ContinuousStateSpace};

struct Case {
    name: &'static str,
    a: Vec<Vec<f64>>,
    b: Vec<f64>,
    phi: Box<dyn Fn(f64) -> Vec<Vec<f64>>>,
    gamma: Box<dyn Fn(f64) -> Vec<f64>>,
}

fn mat(rows: &[Vec<f64>]) -> Mat<f64> {
    Mat::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

fn cases() -> Vec<Case> {
    let (p, w, s) = (3.0, 7.0, 0.4);
    let (i, c) = (0.2817, 0.05);
    vec![
        Case {
            name: "first-order lag ẋ = −p x + u",
            a: vec![vec![-p]],
            b: vec![1.0],
            phi: Box::new(move |h| vec![vec![(-p * h).exp()]]),
            gamma: Box::new(move |h| vec![(1.0 - (-p * h).exp()) / p]),
        },
        Case {
            name: "double integrator (rigid body without damping)",
            a: vec![vec![0.0, 1.0], vec![0.0, 0.0]],
            b: vec![0.0, 1.0],
            phi: Box::new(|h| vec![vec![1.0, h], vec![0.0, 1.0]]),
            gamma: Box::new(|h| vec![h * h / 2.0, h]),
        },
        Case {
            name: "damped rigid body I θ̈ + c θ̇ = τ",
            a: vec![vec![0.0, 1.0], vec![0.0, -c / i]],
            b: vec![0.0, 1.0 / i],
            phi: Box::new(move |h| {
                let e = (-c / i * h).exp();
                vec![vec![1.0, i / c * (1.0 - e)], vec![0.0, e]]
            }),
            gamma: Box::new(move |h| {
                let e = (-c / i * h).exp();
                vec![(h - i / c * (1.0 - e)) / c, (1.0 - e) / c]
            }),
        },
        Case {
            name: "damped rotation [[−s, w], [−w, −s]]",
            a: vec![vec![-s, w], vec![-w, -s]],
            b: vec![1.0, 0.0],
            phi: Box::new(move |h| {
                let e = (-s * h).exp();
                let (sn, cs) = (w * h).sin_cos();
                vec![vec![e * cs, e * sn], vec![-e * sn, e * cs]]
            }),
            gamma: Box::new(move |h| {
                // ∫₀ʰ e^{−sτ}[cos wτ, −sin wτ] dτ
                let e = (-s * h).exp();
                let (sn, cs) = (w * h).sin_cos();
                let d = s * s + w * w;
                vec![
                    (s - e * (s * cs - w * sn)) / d,
                    -(w - e * (s * sn + w * cs)) / d,
                ]
            }),
        },
    ]
}

#[test]
fn zoh_matches_closed_forms_for_every_case() {
    for case in cases() {
        let n = case.b.len();
        let sys = ContinuousStateSpace {
            a: mat(&case.a),
            b: Mat::from_fn(n, 1, |r, _| case.b[r]),
            c: Mat::from_fn(1, n, |_, j| if j == 0 { 1.0 } else { 0.0 }),
        };
        // Short and long periods: the long ones force scaling and squaring.
        for h in [1e-4, 0.01, 0.37, 5.0, 40.0] {
            let d = sys.discretize(h).unwrap();
            let (phi, gamma) = ((case.phi)(h), (case.gamma)(h));
            for r in 0..n {
                for col in 0..n {
                    assert_relative_eq!(
                        d.phi[(r, col)],
                        phi[r][col],
                        epsilon = 1e-13,
                        max_relative = 1e-12
                    );
                }
                assert_relative_eq!(
                    d.gamma[(r, 0)],
                    gamma[r],
                    epsilon = 1e-13,
                    max_relative = 1e-12
                );
            }
            let _ = case.name;
        }
    }
}

#[test]
fn expm_of_a_large_norm_rotation_stays_orthogonal() {
    // ‖A‖ = 500 forces ~7 squarings; exp of a skew matrix is a rotation.
    let w = 500.0;
    let a = Mat::from_fn(2, 2, |i, j| match (i, j) {
        (0, 1) => w,
        (1, 0) => -w,
        _ => 0.0,
    });
    let e = expm(&a).unwrap();
    assert_relative_eq!(e[(0, 0)], w.cos(), epsilon = 1e-12);
    assert_relative_eq!(e[(0, 1)], w.sin(), epsilon = 1e-12);
    let det = e[(0, 0)] * e[(1, 1)] - e[(0, 1)] * e[(1, 0)];
    assert_relative_eq!(det, 1.0, epsilon = 1e-12);
}

#[test]
fn expm_rejects_non_finite_and_non_square_input() {
    let a = Mat::from_fn(2, 2, |i, j| if i == j { f64::NAN } else { 0.0 });
    assert!(expm(&a).is_err());
    let a = Mat::<f64>::zeros(2, 3);
    assert!(expm(&a).is_err());
}

#[test]
fn discretize_rejects_bad_periods() {
    let sys = ContinuousStateSpace {
        a: Mat::zeros(1, 1),
        b: Mat::from_fn(1, 1, |_, _| 1.0),
        c: Mat::from_fn(1, 1, |_, _| 1.0),
    };
    for h in [0.0, -0.01, f64::NAN, f64::INFINITY] {
        let err = sys.discretize(h).unwrap_err().to_string();
        assert!(err.contains("`h`"), "{err}");
    }
}

#[test]
fn poly_from_roots_multiplies_out_conjugate_pairs() {
    use faer::c64;
    // (1 − q⁻¹)(1 − 2·0.5cos(1) q⁻¹ + 0.25 q⁻²)
    let z = c64::new(0.5 * 1f64.cos(), 0.5 * 1f64.sin());
    let p = poly_from_roots(&[c64::new(1.0, 0.0), z, z.conj()]);
    let c1 = -1f64.cos();
    let expected = [1.0, -1.0 + c1, 0.25 - c1, -0.25];
    for (a, b) in p.iter().zip(expected) {
        assert_relative_eq!(*a, b, epsilon = 1e-15);
    }
}
