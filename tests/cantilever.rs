//! Appendix B modal data: computed values against closed forms and against
//! the printed Table B.1 (errata in docs/thesis-errata.md).

use approx::assert_relative_eq;
use gpcmod::plant::cantilever::{frequency_root, modes, Beam, THESIS_TABLE_B1};

#[test]
fn roots_solve_the_cantilever_frequency_equation() {
    // cos·cosh = −1 (the printed B.7 "= 1" is a misprint).
    for k in 1..=5 {
        let x = frequency_root(k);
        assert!(
            (x.cos() * x.cosh() + 1.0).abs() < 1e-9 * x.cosh(),
            "root {k}"
        );
        // The classical asymptote (2k − 1)π/2.
        assert!((x - (2 * k - 1) as f64 * std::f64::consts::FRAC_PI_2).abs() < 0.31);
    }
    assert_relative_eq!(frequency_root(1), 1.875_104_068_711_961, epsilon = 1e-13);
    assert_relative_eq!(frequency_root(2), 4.694_091_132_974_175, epsilon = 1e-12);
}

#[test]
fn integrals_match_their_closed_forms() {
    let beam = Beam::default();
    for m in modes(&beam, 5).unwrap() {
        // D = ±½ on the roots; I1 = 2mD/b² (B.11); I2 = mL/4; I3 = ω² I2.
        assert_relative_eq!(m.d.abs(), 0.5, epsilon = 1e-10);
        assert_relative_eq!(
            m.i1,
            2.0 * beam.mass_per_length * m.d / (m.bl * m.bl),
            max_relative = 1e-10
        );
        assert_relative_eq!(
            m.i2,
            beam.mass_per_length * beam.length / 4.0,
            max_relative = 1e-10
        );
        assert_relative_eq!(m.i3, m.omega * m.omega * m.i2, max_relative = 1e-9);
    }
}

#[test]
fn mode_shapes_meet_the_boundary_conditions() {
    let beam = Beam::default();
    for m in modes(&beam, 5).unwrap() {
        assert!(m.shape(0.0).abs() < 1e-12);
        assert_relative_eq!(m.shape(beam.length), 1.0, epsilon = 1e-9);
        assert!(m.curvature(beam.length).abs() < 1e-6 * m.bl * m.bl);
    }
}

#[test]
fn printed_table_agrees_with_the_physics_where_it_can() {
    let beam = Beam::default();
    let computed = modes(&beam, 5).unwrap();
    let sqrt_ei_m = (beam.ei / beam.mass_per_length).sqrt();
    for (k, (row, m)) in THESIS_TABLE_B1.iter().zip(&computed).enumerate() {
        // The printed roots are the cantilever's within 1.5 units of their
        // last printed digit (1.8752, 4.6942, 10.9956 are high by ~one) ...
        let unit = if [2, 4].contains(&k) { 1e-3 } else { 1e-4 };
        assert!(
            (row.bl - m.bl).abs() <= 1.5 * unit,
            "mode {} bl {} vs {}",
            k + 1,
            row.bl,
            m.bl
        );
        // ... and the printed ω follow from the printed roots, ω = (bL)²√(EI/m).
        if k != 2 {
            assert_relative_eq!(row.omega, row.bl * row.bl * sqrt_ei_m, max_relative = 5e-5);
        }
        if let Some(d) = row.d {
            assert_relative_eq!(d, m.d, epsilon = 1e-9);
        }
        if let Some(i2) = row.i2 {
            assert_relative_eq!(i2, m.i2, epsilon = 5e-5);
        }
    }
    // I1 to the printed digits, except mode 3's misprint 0.00138 for 0.0137.
    for k in [0usize, 1, 3, 4] {
        let digits = if k == 0 { 1e-4 } else { 1e-5 };
        assert!(
            (THESIS_TABLE_B1[k].i1 - computed[k].i1).abs() <= 0.5 * digits + 1e-9,
            "I1 of mode {}",
            k + 1
        );
    }
    assert_relative_eq!(computed[2].i1, 0.0137, epsilon = 5e-5);
    assert!((THESIS_TABLE_B1[2].i1 - computed[2].i1).abs() > 0.01);
    // Mode 3's ω: printed 1606, physics 1608.
    assert!((computed[2].omega - 1608.0).abs() < 0.5);
}

#[test]
fn printed_delta_is_b9_evaluated_in_degrees() {
    // Δ = (sin bL − sinh bL)/(cos bL + cosh bL) with sin/cos of bL *degrees*
    // reproduces the printed −0.7266, −0.9805, −0.99998, −0.9999 from the
    // printed roots; in radians the values are −0.7341, −1.0185, ...
    // Modes 1 and 2 carry the evidence (modes 4 and 5 are ≈ −1 either way).
    let computed = modes(&Beam::default(), 2).unwrap();
    for (k, row) in THESIS_TABLE_B1[..2].iter().enumerate() {
        let deg = row.bl.to_radians();
        let delta_deg = (deg.sin() - row.bl.sinh()) / (deg.cos() + row.bl.cosh());
        let printed = row.delta.unwrap();
        assert!(
            (delta_deg - printed).abs() <= 1e-4,
            "mode {}: printed Δ {printed} vs degrees {delta_deg}",
            k + 1
        );
        assert!(
            (computed[k].delta - printed).abs() > 5e-3,
            "mode {}: radians value {} is not the printed one",
            k + 1,
            computed[k].delta
        );
    }
    for row in &THESIS_TABLE_B1[3..] {
        let deg = row.bl.to_radians();
        let delta_deg = (deg.sin() - row.bl.sinh()) / (deg.cos() + row.bl.cosh());
        assert!((delta_deg - row.delta.unwrap()).abs() <= 1e-4);
    }
    assert_relative_eq!(computed[0].delta, -0.734_095_5, epsilon = 1e-6);
}

#[test]
fn printed_b10_does_not_normalise() {
    // B.10 as printed: (cosh bL + cos bL)/(2 sinh bL cosh bL) ≠ ±½.
    let bl = frequency_root(1);
    let printed_b10 = (bl.cosh() + bl.cos()) / (2.0 * bl.sinh() * bl.cosh());
    assert!((printed_b10.abs() - 0.5).abs() > 0.3);
}

#[test]
fn bad_beams_are_rejected_by_name() {
    let beam = Beam {
        ei: -1.0,
        ..Beam::default()
    };
    let err = modes(&beam, 1).unwrap_err().to_string();
    assert!(err.contains("beam.ei"), "{err}");
}
