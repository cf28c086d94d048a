//! The flexible link's sampled models against the thesis's printed
//! eqs 3.19–3.23 (errata: docs/thesis-errata.md), and against closed forms.

use approx::assert_relative_eq;
use gpcmod::discrete::Arx;
use gpcmod::plant::flexible_link::{
    FlexibleLink, FlexibleLinkConfig, FlexibleLinkModel, ModalParameters,
};
use gpcmod::plant::{open_loop, ParameterSource, Plant};

const H: f64 = 0.01;

fn thesis_arx(modes: usize) -> Arx {
    FlexibleLinkConfig {
        modes,
        source: ParameterSource::Thesis,
        ..Default::default()
    }
    .model()
    .unwrap()
    .arx(H)
    .unwrap()
}

/// Printed coefficients: y-coefficients as printed (right-hand side, so
/// a_i = −printed) and b in units of 1e-3 as printed.
struct Printed {
    y: &'static [f64],
    b_e3: &'static [f64],
}

const EQ_3_20: Printed = Printed {
    y: &[3.1423, -4.1531, 2.8781, -0.8673],
    b_e3: &[0.1458, 0.0173, -0.0405, 0.1344],
};
const EQ_3_21: Printed = Printed {
    y: &[1.5506, -0.4874, 0.5763, -1.2837, 1.0311, -0.3870],
    b_e3: &[0.0534, 0.4899, 0.1043, -0.1471, 0.1764, 0.0187],
};
const EQ_3_22: Printed = Printed {
    y: &[
        0.0662, 2.0013, 0.6734, -1.7043, -1.1544, 0.9074, 0.6223, -0.4120,
    ],
    b_e3: &[
        0.0576, 0.5583, 0.8196, -0.1301, -0.6113, 0.0127, 0.1971, 0.0217,
    ],
};
const EQ_3_23: Printed = Printed {
    y: &[
        1.1390, 1.2433, -1.3167, -1.1016, 0.9544, 0.8454, -1.0645, -0.3661, 0.8878, -0.3062,
    ],
    b_e3: &[
        0.0583, 0.4965, 0.2602, -0.6346, 0.0219, 0.4743, -0.2846, -0.1749, 0.1224, 0.0172,
    ],
};

/// Largest |ours − printed| over the a's (skipping index `skip_a`, 1-based)
/// and over the b's in units of 1e-3.
fn deviation(arx: &Arx, p: &Printed, skip_a: Option<usize>) -> (f64, f64) {
    assert_eq!(arx.order(), p.y.len());
    let da = (1..=p.y.len())
        .filter(|i| Some(*i) != skip_a)
        .map(|i| (-arx.a[i] - p.y[i - 1]).abs())
        .fold(0.0, f64::max);
    let db = arx
        .b
        .iter()
        .zip(p.b_e3)
        .map(|(b, pb)| (b * 1e3 - pb).abs())
        .fold(0.0, f64::max);
    (da, db)
}

#[test]
fn eq_3_19_rigid_body() {
    let arx = thesis_arx(0);
    // y(t) = 1.9982 y(t−1) − 0.9982 y(t−2) + …, to the printed digits.
    assert!((-arx.a[1] - 1.9982).abs() <= 0.5e-4);
    assert!((-arx.a[2] + 0.9982).abs() <= 0.5e-4);
    // b₂ is printed "0.1773" without its 10⁻³; b₁ is printed 0.17774e-3 but
    // the physics gives 0.17739e-3 (= h²/2I to first order).
    assert!((arx.b[1] - 0.1773e-3).abs() <= 0.5e-7);
    assert!((arx.b[0] - 0.17739e-3).abs() <= 0.5e-8);
    assert!((arx.b[0] - 0.17774e-3).abs() > 3e-7);
    // Closed form: (1 − q⁻¹)(1 − e^{−c h / I} q⁻¹).
    let e = (-0.05 * H / 0.2817f64).exp();
    assert_relative_eq!(arx.a[1], -(1.0 + e), epsilon = 1e-13);
    assert_relative_eq!(arx.a[2], e, epsilon = 1e-13);
}

#[test]
fn eq_3_20_one_mode_to_the_printed_digits() {
    let (da, db) = deviation(&thesis_arx(1), &EQ_3_20, None);
    assert!(da <= 0.5e-4, "a deviates by {da}");
    assert!(db <= 0.5e-4, "b deviates by {db}e-3");
}

#[test]
fn eq_3_21_two_modes_within_the_sensitivity_of_the_rounded_inputs() {
    // Not to the printed digits: I_T − ΣI1²/I2 = 0.00123 makes the model
    // sensitive to Table B.1's rounding; the printed values give 1.7e-3.
    let (da, db) = deviation(&thesis_arx(2), &EQ_3_21, None);
    assert!(da <= 2e-3, "a deviates by {da}");
    assert!(db <= 7e-4, "b deviates by {db}e-3");
    assert!(
        da > 0.5e-4,
        "now reproduces 3.21 to the digit: update docs/thesis-errata.md"
    );
}

#[test]
fn eq_3_22_three_modes_needs_a_total_inertia_of_0_2818() {
    // With the printed I_T = 0.2817 the 3-mode model is nowhere near 3.22;
    // with I_T = 0.2818 (all else as printed, mode 3's blanks filled) it is
    // within 1e-3.
    let printed = FlexibleLinkConfig {
        modes: 3,
        source: ParameterSource::Thesis,
        ..Default::default()
    }
    .modal_parameters()
    .unwrap();
    let (da, _) = deviation(
        &FlexibleLinkModel::new(printed.clone(), 0.05)
            .unwrap()
            .arx(H)
            .unwrap(),
        &EQ_3_22,
        None,
    );
    assert!(da > 1.0, "a deviates by only {da}");
    let shifted = ModalParameters {
        total_inertia: 0.2818,
        ..printed
    };
    let (da, db) = deviation(
        &FlexibleLinkModel::new(shifted, 0.05)
            .unwrap()
            .arx(H)
            .unwrap(),
        &EQ_3_22,
        None,
    );
    assert!(da <= 1e-3, "a deviates by {da}");
    assert!(db <= 1e-3, "b deviates by {db}e-3");
}

#[test]
fn eq_3_23_four_modes() {
    // a₄ is misprinted (−1.1016; the physics and the zero-sum rule give −1.0173).
    let arx = thesis_arx(4);
    let (da, db) = deviation(&arx, &EQ_3_23, Some(4));
    assert!(da <= 2e-3, "a deviates by {da}");
    assert!(db <= 3e-4, "b deviates by {db}e-3");
    assert!((-arx.a[4] - (-1.0173)).abs() <= 0.5e-4);
    let printed_sum: f64 = 1.0 - EQ_3_23.y.iter().sum::<f64>();
    assert!(
        printed_sum.abs() > 0.05,
        "printed 3.23 sums to {printed_sum}"
    );

    // Consistency witness: inputs inside the rounding of every printed Table
    // B.1 cell (and of the blank mode-3 cells) that reproduce all of 3.23
    // but a₄ to within 0.6 units of its last printed digit.
    let witness = ModalParameters {
        total_inertia: 0.2817,
        i1: vec![0.2404, -0.03835, 0.001_380_141_139_654_91, -0.00699],
        i2: vec![0.2113, 0.2113, 0.211_324_939_918_136_6, 0.2113],
        i3: vec![
            1_774.416_887_869_717,
            69_681.416_426_756_8,
            544_992.566_8,
            2_097_707.489_043_111,
        ],
    };
    for (v, printed, half) in [
        (witness.i1[2], 0.00138, 0.5e-5),
        (witness.i3[0], 1774.4, 0.05),
        (witness.i3[1], 69681.4, 0.05),
        (witness.i3[3], 2097707.0, 0.5),
    ] {
        assert!(
            (v - printed).abs() <= half,
            "{v} is outside the rounding of {printed}"
        );
    }
    let (da, db) = deviation(
        &FlexibleLinkModel::new(witness, 0.05)
            .unwrap()
            .arx(H)
            .unwrap(),
        &EQ_3_23,
        Some(4),
    );
    assert!(
        da <= 0.6e-4 && db <= 0.6e-4,
        "witness deviates by {da}, {db}e-3"
    );
}

#[test]
fn every_model_integrates_and_has_order_2n_plus_2() {
    for source in [ParameterSource::Physics, ParameterSource::Thesis] {
        for modes in 0..=5 {
            let arx = FlexibleLinkConfig {
                modes,
                source,
                ..Default::default()
            }
            .model()
            .unwrap()
            .arx(H)
            .unwrap();
            assert_eq!(arx.order(), 2 * modes + 2);
            let sum: f64 = arx.a.iter().sum();
            assert!(sum.abs() < 1e-11, "{source} {modes} modes: A(1) = {sum}");
        }
    }
}

#[test]
fn rigid_body_follows_its_closed_form() {
    // I θ̈ + c θ̇ = τ from rest: θ(t) = (τ/c)(t − T(1 − e^{−t/T})), T = I/c.
    let cfg = FlexibleLinkConfig {
        modes: 0,
        ..Default::default()
    };
    let mut link = FlexibleLink::new(&cfg, H).unwrap();
    let (tau, i, c) = (0.3, cfg.beam.rigid_inertia(), cfg.damping);
    let t_c = i / c;
    let mut y = [0.0; 2];
    for k in 1..=1000 {
        link.step(&[tau]).unwrap();
        link.outputs(&mut y);
        let t = k as f64 * H;
        let exact = tau / c * (t - t_c * (1.0 - (-t / t_c).exp()));
        // Van Loan's Γ carries ~1e-16 absolute error against the unit blocks.
        assert_relative_eq!(y[1], exact, epsilon = 1e-14, max_relative = 1e-11);
        assert_relative_eq!(y[0], y[1], epsilon = 0.0);
    }
}

#[test]
fn arx_difference_equation_reproduces_the_state_space_plant() {
    for modes in 0..=5 {
        let cfg = FlexibleLinkConfig {
            modes,
            ..Default::default()
        };
        let mut link = FlexibleLink::new(&cfg, H).unwrap();
        let arx = link.model().arx(H).unwrap();
        let n = arx.order();
        let (mut ys, mut us) = (vec![0.0; n], vec![0.0; n]);
        let mut out = vec![0.0; link.output_names().len()];
        for k in 0..400 {
            let u = (0.05 * k as f64).sin() + if k % 37 < 11 { 0.5 } else { 0.0 };
            link.step(&[u]).unwrap();
            link.outputs(&mut out);
            us.rotate_right(1);
            us[0] = u;
            let y_arx = arx.predict(&ys, &us);
            ys.rotate_right(1);
            ys[0] = y_arx;
            assert_relative_eq!(y_arx, out[0], epsilon = 1e-9, max_relative = 1e-8);
        }
    }
}

#[test]
fn sampled_plant_agrees_with_continuous_simulation() {
    // Thesis 3.2.5's remark: discrete and continuous models behave the same.
    // The continuous reference is RK4 on ẋ = Ax + Bu with 4000 sub-steps per
    // sample (ω·dt ≤ 5e-3 for the fastest 2-mode pole), u held.
    let cfg = FlexibleLinkConfig {
        modes: 2,
        ..Default::default()
    };
    let mut link = FlexibleLink::new(&cfg, H).unwrap();
    let ss = link.model().state_space.clone();
    let n = ss.order();
    let mut x = vec![0.0; n];
    let mut rk = gpcmod::plant::ode::Rk4::new(n);
    let sub = 4000;
    for k in 0..100 {
        let u = [if (k / 25) % 2 == 0 { 0.2 } else { -0.2 }];
        link.step(&u).unwrap();
        for _ in 0..sub {
            rk.step(&mut x, H / sub as f64, |x, dx| ss.derivative(x, &u, dx));
        }
        for (a, b) in link.state().iter().zip(&x) {
            assert_relative_eq!(a, b, epsilon = 1e-10, max_relative = 1e-7);
        }
    }
}

#[test]
fn hub_coupled_modes_alias_at_h_0_01() {
    let nyquist = std::f64::consts::PI / H;
    for source in [ParameterSource::Physics, ParameterSource::Thesis] {
        for modes in 1..=5 {
            let model = FlexibleLinkConfig {
                modes,
                source,
                ..Default::default()
            }
            .model()
            .unwrap();
            let w = model.coupled_frequencies().unwrap();
            assert_eq!(w.len(), modes);
            assert!(
                w[0] > nyquist,
                "{source} {modes}: lowest coupled mode {} rad/s",
                w[0]
            );
        }
    }
    // With one mode the coupled frequency is ω₁ √(I_T / (I_T − I1²/I2)).
    let p = FlexibleLinkConfig {
        modes: 1,
        ..Default::default()
    }
    .modal_parameters()
    .unwrap();
    let w1 = (p.i3[0] / p.i2[0]).sqrt() * (p.total_inertia / p.residual_hub_inertia()).sqrt();
    let model = FlexibleLinkModel::new(p, 0.0).unwrap();
    assert_relative_eq!(
        model.coupled_frequencies().unwrap()[0],
        w1,
        max_relative = 1e-10
    );
}

#[test]
fn positive_torque_turns_the_tip_positive() {
    let mut link = FlexibleLink::new(&FlexibleLinkConfig::default(), H).unwrap();
    let mut tip = Vec::new();
    open_loop(&mut link, 300, |_, u| u[0] = 0.1, |row| tip.push(row[2])).unwrap();
    assert!(tip[299] > 0.5 && tip.windows(2).skip(10).all(|w| w[1] > w[0] - 1e-6));
}

#[test]
fn bad_configuration_is_rejected_by_name() {
    let err = |cfg: FlexibleLinkConfig| FlexibleLink::new(&cfg, H).unwrap_err().to_string();
    assert!(err(FlexibleLinkConfig {
        modes: 6,
        ..Default::default()
    })
    .contains("`modes`"));
    assert!(err(FlexibleLinkConfig {
        damping: -0.1,
        ..Default::default()
    })
    .contains("`damping`"));
    assert!(err(FlexibleLinkConfig {
        damping: f64::NAN,
        ..Default::default()
    })
    .contains("`damping`"));
    assert!(FlexibleLink::new(&FlexibleLinkConfig::default(), -0.01)
        .unwrap_err()
        .to_string()
        .contains("`h`"));
    let mut link = FlexibleLink::new(&FlexibleLinkConfig::default(), H).unwrap();
    let before = link.state().to_vec();
    assert!(link.step(&[f64::NAN]).is_err());
    assert_eq!(link.state(), &before[..]);
}

#[test]
fn a_mode_that_appears_keeps_the_hub_and_old_modes_and_starts_the_new_one_at_rest() {
    use gpcmod::plant::flexible_link::{
        FlexibleLink, FlexibleLinkConfig, ModeChange, ModeChangingLink,
    };
    use gpcmod::plant::Plant;
    use gpcmod::snapshot::{Restore, SnapshotWriter};
    let one = FlexibleLinkConfig {
        modes: 1,
        ..Default::default()
    };
    let two = FlexibleLinkConfig {
        modes: 2,
        ..Default::default()
    };
    let mut growing = ModeChangingLink::new(&one, 0.01, ModeChange { at: 0.5, modes: 2 }).unwrap();
    let mut reference = FlexibleLink::new(&one, 0.01).unwrap();
    let tau = |k: usize| if k < 20 { 0.02 } else { -0.01 };
    let (mut a, mut b) = (vec![0.0; 3], vec![0.0; 3]);
    for k in 0..50 {
        growing.outputs(&mut a);
        reference.outputs(&mut b);
        assert_eq!(a, b, "before the change, sample {k}");
        growing.step(&[tau(k)]).unwrap();
        reference.step(&[tau(k)]).unwrap();
    }
    // From here on it is the 2-mode link started from [θ, q₁, 0, θ̇, q̇₁, 0].
    let x = reference.state().to_vec();
    let mut after = FlexibleLink::new(&two, 0.01).unwrap();
    let mut w = SnapshotWriter::default();
    w.f64s(&[x[0], x[1], 0.0, x[2], x[3], 0.0]);
    let bytes = w.into_bytes();
    after
        .restore(&mut gpcmod::snapshot::SnapshotReader::new(&bytes))
        .unwrap();
    // The 1-mode reference stepped once past the switch; redo that step on the 2-mode link.
    let mut growing2 = ModeChangingLink::new(&one, 0.01, ModeChange { at: 0.5, modes: 2 }).unwrap();
    for k in 0..50 {
        growing2.step(&[tau(k)]).unwrap();
    }
    let (mut g, mut r) = (vec![0.0; 3], vec![0.0; 3]);
    for k in 50..120 {
        growing2.outputs(&mut g);
        after.outputs(&mut r);
        assert_eq!(g[..2], r[..2], "after the change, sample {k}");
        growing2.step(&[tau(k)]).unwrap();
        after.step(&[tau(k)]).unwrap();
    }
    assert!(ModeChangingLink::new(&two, 0.01, ModeChange { at: 0.5, modes: 2 }).is_err());
    growing2.reset();
    growing2.outputs(&mut g);
    assert_eq!(g, vec![0.0; 3]);
}

/// docs/mod.md ("what the closed loop can see"): at h = 0.01 s one mode pair
/// of the 2-mode link, and two of the 3-mode link, nearly cancel against
/// zeros of the tip transfer function, so u → y is close to 4th order for
/// all three links. The distances are asserted to the digits docs/mod.md prints.
#[test]
fn sampled_links_have_the_documented_near_pole_zero_cancellations() {
    let expected: [&[f64]; 3] = [&[0.0859], &[0.00248], &[0.00225, 0.0152]];
    for (modes, want) in (1..=3).zip(expected) {
        let arx = FlexibleLinkConfig {
            modes,
            ..FlexibleLinkConfig::default()
        }
        .model()
        .unwrap()
        .arx(0.01)
        .unwrap();
        let pairs = gpcmod::control::poles::near_cancellations(&arx.a, &arx.b, 0.1).unwrap();
        // Conjugate pairs: count each once, by its upper half-plane pole.
        let mut d: Vec<f64> = pairs
            .iter()
            .filter(|p| p.pole.im > 0.0)
            .map(|p| p.distance)
            .collect();
        d.sort_by(f64::total_cmp);
        assert_eq!(pairs.len(), 2 * want.len(), "{modes} modes: {pairs:?}");
        for (got, want) in d.iter().zip(want) {
            let rel = (got - want).abs() / want;
            assert!(rel < 5e-3, "{modes} modes: distance {got} vs {want}");
        }
    }
}
