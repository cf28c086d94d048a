//! The library's public API under bad or extreme input: a typed error,
//! never a panic, and no object left broken by one bad sample.

use gpcmod::control::adaptive::{AdaptiveGpc, AdaptiveGpcConfig};
use gpcmod::control::poles::{gpc_rst, roots};
use gpcmod::estimate::output_error::oe_loss;
use gpcmod::estimate::rls::{Rls, RlsConfig};
use gpcmod::order::machine::{ModConfig, ModOrder};
use gpcmod::snapshot::{Restore, Save, SnapshotReader, SnapshotWriter};
use gpcmod::study::decimate::decimate;
use gpcmod::study::structure::{study, Data, StructureConfig};

fn bytes_of(x: &impl Save) -> Vec<u8> {
    let mut w = SnapshotWriter::default();
    x.save(&mut w);
    w.into_bytes()
}

#[test]
fn a_snapshot_with_an_order_or_a_parameter_out_of_range_is_refused() {
    let cfg = ModConfig::default();
    let m = ModOrder::new(cfg, 0.01, 4).unwrap();
    let mut bytes = bytes_of(&m);
    // The state's tag, its payload if Settling, then the order.
    let tag = u64::from_le_bytes(bytes[..8].try_into().unwrap());
    let at = if tag == 0 { 16 } else { 8 };
    assert_eq!(u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()), 4);
    bytes[at..at + 8].copy_from_slice(&1000u64.to_le_bytes());
    let mut fresh = ModOrder::new(cfg, 0.01, 4).unwrap();
    let e = fresh.restore(&mut SnapshotReader::new(&bytes)).unwrap_err();
    assert!(e.to_string().contains("snapshot.mod.order"), "{e}");

    let marker = 0.123_456_789_f64;
    let rls = Rls::new(RlsConfig {
        order: 2,
        theta0: Some(vec![marker, 0.0, 1.0, 0.0]),
        ..Default::default()
    })
    .unwrap();
    let mut bytes = bytes_of(&rls);
    let pattern = marker.to_bits().to_le_bytes();
    let i = bytes
        .windows(8)
        .position(|w| w == pattern)
        .expect("θ₁ in the snapshot");
    bytes[i..i + 8].copy_from_slice(&f64::NAN.to_bits().to_le_bytes());
    let mut fresh = rls.clone();
    let e = fresh.restore(&mut SnapshotReader::new(&bytes)).unwrap_err();
    assert!(e.to_string().contains("snapshot.estimator.theta"), "{e}");
}

#[test]
fn one_bad_sample_is_refused_and_the_next_good_one_is_taken() {
    let mut cfg = AdaptiveGpcConfig::default();
    cfg.gpc.t_pole = 0.5;
    let w = vec![1.0; cfg.max_n2()];
    let mut c = AdaptiveGpc::new(cfg).unwrap();
    c.step(0.0, 1.0, &w).unwrap();
    assert!(c.step(f64::NAN, 1.0, &w).is_err());
    // The observer's history never saw the NaN.
    c.step(0.1, 1.0, &w).unwrap();

    let mut m = ModOrder::new(ModConfig::default(), 0.01, 4).unwrap();
    m.step(0.0, 0.01);
    assert!(m.step(0.01, f64::NAN).is_none());
    m.step(0.02, 0.01);
    assert!(m.cost().j.is_finite());
}

#[test]
fn degenerate_and_non_finite_data_give_errors_not_panics_or_nan() {
    assert!(roots(&[]).is_err());
    assert!(roots(&[1.0, f64::NAN]).is_err());
    let gpc = gpcmod::control::gpc::GpcConfig::default();
    assert!(gpc_rst(&[f64::NAN], &[1.0], &gpc).is_err());
    assert!(oe_loss(&[], &[], 1, 10, 1).is_err());
    assert!(oe_loss(&[1.0, 2.0, 3.0], &[0.0, 1.0, 0.0], 2, 10, 5).is_err());
    let x = [1.0, 2.0, 3.0];
    assert!(decimate(&x, usize::MAX, 0).is_err());
    assert!(decimate(&[1e308, -1e308, 1e308, 1e308], 2, 0).is_err());
    assert!(decimate(&[1.0, f64::NAN, 1.0], 1, 0).is_err());
    let mut rls = Rls::new(RlsConfig {
        order: 2,
        ..Default::default()
    })
    .unwrap();
    let (y, mut u) = (vec![0.5; 60], vec![1.0; 60]);
    u[0] = f64::NAN;
    assert!(rls.refit(2, &y, &u, 50).is_err());
    let cfg = ModConfig {
        dum: usize::MAX,
        ..Default::default()
    };
    assert!(cfg.validate().unwrap_err().to_string().contains("mod.dum"));
    // A NaN in the validation data is named, not scored as a perfect fit.
    let n = 300;
    let u: Vec<f64> = (0..n).map(|k| ((k * 7919) % 13) as f64 - 6.0).collect();
    let mut yv = vec![0.0; n];
    for k in 1..n {
        yv[k] = 0.5 * yv[k - 1] + u[k - 1];
    }
    let mut bad = yv.clone();
    bad[250] = f64::NAN;
    let e = study(
        Data {
            u: &u[..200],
            y: &yv[..200],
            origin: 0,
        },
        Some(Data {
            u: &u[200..],
            y: &bad[200..],
            origin: 200,
        }),
        &StructureConfig::default(),
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("validation data") && e.to_string().contains("sample 250"),
        "{e}"
    );
}

#[test]
fn sizes_a_caller_sets_are_bounded_before_anything_is_allocated() {
    use gpcmod::control::gpc::{Gpc, GpcConfig};
    use gpcmod::estimate::least_squares::arx_loss;
    use gpcmod::study::order_study::{OpenLoopStudy, StudyConfig};
    assert!(Gpc::new(GpcConfig::default(), usize::MAX, 1).is_err());
    assert!(Gpc::new(GpcConfig::default(), 2, usize::MAX).is_err());
    let y = vec![0.0; 100];
    assert!(arx_loss(&y, &y, usize::MAX, 10).is_err());
    let at = StudyConfig {
        at: usize::MAX,
        twin_order: Some(2),
        ..Default::default()
    };
    assert!(OpenLoopStudy::new(at, None).is_err());
    let points = StudyConfig {
        history_points: usize::MAX,
        ..Default::default()
    };
    assert!(OpenLoopStudy::new(points, None).is_err());
    let u: Vec<f64> = (0..300).map(|k| ((k * 7919) % 13) as f64).collect();
    let d = Data {
        u: &u,
        y: &u,
        origin: usize::MAX,
    };
    assert!(study(d, None, &StructureConfig::default()).is_err());
    let cfg = StructureConfig {
        delay_model: (usize::MAX, 2),
        ..Default::default()
    };
    let d = Data {
        u: &u,
        y: &u,
        origin: 0,
    };
    assert!(study(d, None, &cfg).is_err());
}

#[test]
fn a_model_asked_for_an_input_output_or_order_it_lacks_gives_an_error() {
    use gpcmod::control::delay_check::{PriorDelayCheck, MAX_CANDIDATES};
    use gpcmod::plant::flexible_link::FlexibleLinkConfig;
    use gpcmod::sim::config::{initial_theta, EstimatorInit, PlantSpec};
    let sampled = FlexibleLinkConfig::default()
        .model()
        .unwrap()
        .discretize(0.01)
        .unwrap();
    let e = sampled.to_arx(1, 0).unwrap_err().to_string();
    assert!(e.contains("input") && e.contains("input count, 1"), "{e}");
    let e = sampled.to_arx(0, 99).unwrap_err().to_string();
    assert!(e.contains("output"), "{e}");
    assert!(sampled.to_arx(0, 0).is_ok());
    let plant = gpcmod::sim::scenario::find("fig6.4-B")
        .unwrap()
        .config
        .plant;
    let e = initial_theta(&plant, 0, usize::MAX, EstimatorInit::PlantFamily, 1.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("estimator.order"), "{e}");
    assert!(matches!(plant, PlantSpec::FlexibleLink { .. }));
    // The dead-time check's candidates at the end of the range.
    let check = PriorDelayCheck::new(&[0.5, 1.0], usize::MAX, 0);
    assert_eq!(check.highest(), usize::MAX);
    let check = PriorDelayCheck::new(&[0.5, 1.0], 0, usize::MAX);
    assert_eq!(check.highest(), MAX_CANDIDATES - 1);
}
