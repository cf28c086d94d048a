//! The hydraulic arm (thesis ch. 4): the linearised model against eq. 4.21,
//! the nonlinear simulation against the linear one where they must agree,
//! and physical sanity (signs, pressure bounds, energy, equilibrium).

use approx::assert_relative_eq;
use gpcmod::plant::hydraulic_arm::{HydraulicArm, HydraulicArmConfig, ServoValve, ValveModel};
use gpcmod::plant::hydraulic_linear::{
    HydraulicLinearParameters, Link, THESIS_B_FIT_INERTIA, THESIS_INERTIA,
};
use gpcmod::plant::{open_loop, Plant};

#[test]
fn thesis_linear_model_reproduces_eq_4_21() {
    let arx = HydraulicLinearParameters::thesis().arx(0.005).unwrap();
    // a₁..a₃ to the printed digits.
    for (a, printed) in arx.a[1..].iter().zip([-2.9326, 2.8652, -0.9326]) {
        assert!((a - printed).abs() <= 0.5e-4, "{a} vs {printed}");
    }
    // b₁..b₃ within 1 % (b₃ printed 5.348e-6 reads 5.348e-7; 4.21 writes b₁ for b₃).
    for (b, printed) in arx.b.iter().zip(PRINTED_B) {
        assert_relative_eq!(*b, printed, max_relative = 1e-2);
    }
}

const PRINTED_B: [f64; 3] = [0.000000554, 0.000002177, 5.348e-7];

#[test]
fn printed_b_fit_best_at_j_2522_which_misses_a2() {
    let p = HydraulicLinearParameters {
        inertia: THESIS_B_FIT_INERTIA,
        ..HydraulicLinearParameters::thesis()
    };
    assert_eq!(HydraulicLinearParameters::thesis().inertia, THESIS_INERTIA);
    let arx = p.arx(0.005).unwrap();
    for (b, printed) in arx.b.iter().zip(PRINTED_B) {
        assert_relative_eq!(*b, printed, max_relative = 5e-4);
    }
    assert!((arx.a[2] - 2.8652).abs() > 0.5e-4, "a₂ = {}", arx.a[2]);
}

#[test]
fn printed_a_polynomial_needs_a_very_large_inertia() {
    // (1 − q⁻¹)²(1 − 0.9326 q⁻¹): a near-double integrator, the slow pole
    // −2 D_m²/(J K_p) being tiny only for J in the thousands (mixed units).
    let p = HydraulicLinearParameters::thesis();
    let poles = p.poles().unwrap();
    let fast = (poles[1].re * 0.005).exp();
    let slow = (poles[2].re * 0.005).exp();
    // The fast pole is exp(−(β/V) K_p h) and the slow one rounds to 1.
    assert_relative_eq!(fast, (-3.0 * 4.65 * 0.005f64).exp(), max_relative = 1e-4);
    assert!(slow > 0.9999 && slow < 1.0, "slow pole {slow}");
    assert!((slow * fast - 0.9326).abs() <= 0.5e-4);
    // With the 1/g restored (J = 2500 kg·cm² = 2.549 kgf·cm·s²) the printed A breaks.
    let small = HydraulicLinearParameters {
        inertia: THESIS_INERTIA / 980.665,
        ..p
    }
    .arx(0.005)
    .unwrap();
    assert!((small.a[1] + 2.9326).abs() > 1e-3);
    // In consistent units (1/g restored) the same arm is a lightly damped
    // oscillator instead: complex poles.
    let phys = HydraulicLinearParameters::physics(Link::Two)
        .poles()
        .unwrap();
    assert!(phys[1].im.abs() > 1.0);
}

/// A two-link arm whose first joint cannot move (huge first link mass):
/// joint 2 then is exactly the linear single-joint model with J = m₂l₂².
fn locked_first_joint(valve: ValveModel) -> HydraulicArmConfig {
    HydraulicArmConfig {
        link_mass: [1e12, 1.0],
        gravity: 0.0,
        valve,
        relief_valves: false,
        substeps: 20,
        ..Default::default()
    }
}

#[test]
fn nonlinear_arm_with_linear_valve_matches_the_linear_model() {
    let mut arm = HydraulicArm::new(locked_first_joint(ValveModel::Linear)).unwrap();
    let arx = HydraulicLinearParameters::physics(Link::Two)
        .arx(0.005)
        .unwrap();
    let (mut ys, mut us) = ([0.0; 3], [0.0; 3]);
    let mut out = [0.0; 8];
    for k in 0..400 {
        let u = if (k / 60) % 2 == 0 { 2e-4 } else { -1e-4 };
        arm.step(&[0.0, u]).unwrap();
        arm.outputs(&mut out);
        us.rotate_right(1);
        us[0] = u;
        let y = arx.predict(&ys, &us);
        ys.rotate_right(1);
        ys[0] = y;
        assert_relative_eq!(out[1], y, epsilon = 1e-9, max_relative = 1e-6);
        assert!(out[0].abs() < 1e-9);
    }
}

#[test]
fn square_root_valve_agrees_with_its_linearisation_for_small_openings() {
    // Around x_v = 0 with P_in = P_out = P_sup/2 the square-root law's flow
    // gain is K_v √(P_sup/2) — the thesis's K_x = 1387 (cm³/s)/cm is that
    // value at 65 kgf/cm² to 0.2 %.
    let cfg = HydraulicArmConfig::default();
    let kx = cfg.valve_coefficient * (cfg.supply_pressure / 2.0).sqrt();
    assert_relative_eq!(kx, cfg.kx, max_relative = 2e-3);
}

#[test]
fn opening_the_valve_drives_the_joint_the_right_way() {
    for sign in [1.0, -1.0] {
        let mut arm = HydraulicArm::new(HydraulicArmConfig::default()).unwrap();
        let p0 = arm.pressures();
        for _ in 0..20 {
            arm.step(&[sign * 1e-4, 0.0]).unwrap();
        }
        let p = arm.pressures();
        assert!(sign * arm.angles()[0] > 1e-3, "θ1 = {}", arm.angles()[0]);
        assert!(
            sign * (p[0] - p[1]) > sign * (p0[0] - p0[1]),
            "load pressure follows the spool"
        );
    }
}

#[test]
fn pressures_stay_within_return_and_supply_without_relief_valves() {
    let cfg = HydraulicArmConfig {
        relief_valves: false,
        ..Default::default()
    };
    let (pr, ps) = (cfg.return_pressure, cfg.supply_pressure);
    let mut arm = HydraulicArm::new(cfg).unwrap();
    let mut seen = (f64::MAX, f64::MIN);
    open_loop(
        &mut arm,
        400,
        |k, u| {
            u[0] = if k < 60 {
                2e-4
            } else if k < 120 {
                -2e-4
            } else {
                0.0
            };
            u[1] = if (k / 40) % 2 == 0 { 1e-4 } else { -1e-4 };
        },
        |row| {
            for p in &row[5..9] {
                seen = (seen.0.min(*p), seen.1.max(*p));
            }
        },
    )
    .unwrap();
    assert!(
        seen.0 >= pr && seen.1 <= ps,
        "pressures ranged over [{}, {}]",
        seen.0,
        seen.1
    );
    assert!(
        seen.1 - seen.0 > 0.1 * (ps - pr),
        "the test exercised the pressures"
    );
}

/// The arm (relief valves off, 40 sub-steps) after a 0.2 s push on both
/// spools, ready to run with them closed.
fn pushed_arm(motor_damping: f64) -> HydraulicArm {
    let cfg = HydraulicArmConfig {
        motor_damping,
        relief_valves: false,
        substeps: 40,
        ..Default::default()
    };
    let mut arm = HydraulicArm::new(cfg).unwrap();
    for _ in 0..40 {
        arm.step(&[1e-4, -1e-4]).unwrap();
    }
    arm
}

#[test]
fn energy_is_conserved_with_the_valves_closed() {
    let mut arm = pushed_arm(0.0);
    let e0 = arm.energy();
    let mut moved = 0.0f64;
    for _ in 0..200 {
        arm.step(&[0.0, 0.0]).unwrap();
        moved = moved.max(arm.state()[3].abs());
    }
    assert!(moved > 0.1, "the arm kept moving");
    assert_relative_eq!(arm.energy(), e0, max_relative = 1e-6);
}

/// Largest joint speed over the first and over the last 100 samples of 2 s
/// with both spools closed, after a short push.
fn closed_valve_speeds(motor_damping: f64) -> (f64, f64) {
    let mut arm = pushed_arm(motor_damping);
    let (mut first, mut last) = (0.0f64, 0.0f64);
    for k in 0..400 {
        arm.step(&[0.0, 0.0]).unwrap();
        let speed = arm.state()[3].abs().max(arm.state()[7].abs());
        if k < 100 {
            first = first.max(speed);
        } else if k >= 300 {
            last = last.max(speed);
        }
    }
    (first, last)
}

#[test]
fn closed_valves_leave_the_oil_column_undamped_unless_the_motor_is() {
    // At a closed spool the square-root law has no flow–pressure gain, so
    // the thesis's arm with b_m = 0 (eq. 4.15, no value given) oscillates on
    // its oil columns without decay; b_m = 6 N·m·s/rad (ζ ≈ 0.4 at joint 1)
    // damps it: the envelope e^(−b_m t / 2J₁), J₁ ≈ 1.2 kg·m², falls to 0.02
    // in the 1.5 s between the two windows.
    let (first, last) = closed_valve_speeds(0.0);
    assert!(first > 0.1 && last > 0.3 * first, "{first} {last}");
    let (first, last) = closed_valve_speeds(6.0);
    assert!(first > 0.1 && last < 0.05 * first, "{first} {last}");
}

#[test]
fn initial_pressures_hold_the_arm_against_gravity() {
    let cfg = HydraulicArmConfig {
        initial_angles: [0.3, -0.2],
        ..Default::default()
    };
    let mut arm = HydraulicArm::new(cfg).unwrap();
    for _ in 0..200 {
        arm.step(&[0.0, 0.0]).unwrap();
    }
    let [t1, t2] = arm.angles();
    assert!(
        (t1 - 0.3).abs() < 1e-9 && (t2 + 0.2).abs() < 1e-9,
        "drifted to {t1}, {t2}"
    );
}

#[test]
fn spool_saturates_at_half_a_centimetre() {
    let run = |u: f64| {
        let mut arm = HydraulicArm::new(HydraulicArmConfig::default()).unwrap();
        for _ in 0..10 {
            arm.step(&[u, 0.0]).unwrap();
        }
        arm.state().to_vec()
    };
    assert_eq!(run(0.005), run(0.05));
    assert_ne!(run(0.004), run(0.005));
}

#[test]
fn transport_delay_shifts_the_response_by_whole_samples() {
    let trace = |delay_steps: usize| {
        let mut arm = HydraulicArm::new(HydraulicArmConfig {
            delay_steps,
            ..Default::default()
        })
        .unwrap();
        let mut out = Vec::new();
        open_loop(
            &mut arm,
            60,
            |k, u| u[0] = if k >= 5 { 1e-4 } else { 0.0 },
            |row| out.push(row[3]),
        )
        .unwrap();
        out
    };
    let (plain, delayed) = (trace(0), trace(3));
    assert_eq!(&delayed[3..], &plain[..57]);
    assert!(plain[20] > 0.0);
}

#[test]
fn servovalve_is_a_20_hz_second_order_lag() {
    let cfg = HydraulicArmConfig {
        servo_valve: Some(ServoValve::default()),
        substeps: 20,
        ..Default::default()
    };
    let mut arm = HydraulicArm::new(cfg).unwrap();
    let cmd = 1e-4;
    let mut peak = 0.0f64;
    for _ in 0..100 {
        arm.step(&[cmd, 0.0]).unwrap();
        peak = peak.max(arm.state()[8]);
    }
    // ζ = 0.6: overshoot exp(−ζπ/√(1−ζ²)) = 9.48 %.
    let overshoot = peak / cmd - 1.0;
    assert!((overshoot - 0.0948).abs() < 0.01, "overshoot {overshoot}");
    assert_relative_eq!(arm.state()[8], cmd, max_relative = 1e-4);
}

#[test]
fn higher_supply_pressure_moves_the_joint_faster() {
    let angle = |bar_kgf: f64| {
        let cfg = HydraulicArmConfig {
            supply_pressure: bar_kgf * gpcmod::units::KGF_PER_CM2,
            ..Default::default()
        };
        let mut arm = HydraulicArm::new(cfg).unwrap();
        for _ in 0..40 {
            arm.step(&[1e-4, 0.0]).unwrap();
        }
        arm.angles()[0]
    };
    assert!(angle(250.0) > angle(150.0) && angle(150.0) > angle(65.0));
}

#[test]
fn bad_configuration_and_inputs_are_rejected_by_name() {
    let err = |cfg: HydraulicArmConfig| HydraulicArm::new(cfg).unwrap_err().to_string();
    assert!(err(HydraulicArmConfig {
        supply_pressure: -1.0,
        ..Default::default()
    })
    .contains("supply_pressure"));
    assert!(err(HydraulicArmConfig {
        substeps: 0,
        ..Default::default()
    })
    .contains("substeps"));
    assert!(err(HydraulicArmConfig {
        h: f64::NAN,
        ..Default::default()
    })
    .contains("`h`"));
    let mut arm = HydraulicArm::new(HydraulicArmConfig::default()).unwrap();
    let e = arm.step(&[0.0, f64::INFINITY]).unwrap_err().to_string();
    assert!(e.contains("xv2"), "{e}");
}
