//! Plant sample steps (targets: flexible link, 5 modes ≤ 0.2 µs;
//! hydraulic arm, one 5 ms sample with its RK4 sub-steps ≤ 5 µs).

use criterion::{criterion_group, criterion_main, Criterion};
use gpcmod::plant::flexible_link::{FlexibleLink, FlexibleLinkConfig};
use gpcmod::plant::hydraulic_arm::{HydraulicArm, HydraulicArmConfig, ServoValve};
use gpcmod::plant::Plant;
use std::hint::black_box;

fn flexible_link(c: &mut Criterion) {
    let cfg = FlexibleLinkConfig {
        modes: 5,
        ..Default::default()
    };
    let mut link = FlexibleLink::new(&cfg, 0.01).unwrap();
    let mut k = 0u64;
    c.bench_function("flexible_link_5_modes_step", |b| {
        b.iter(|| {
            k += 1;
            let u = if k % 200 < 100 { 0.01 } else { -0.01 };
            link.step(black_box(&[u])).unwrap();
        })
    });
}

fn hydraulic_arm(c: &mut Criterion) {
    for (name, cfg) in [
        (
            "hydraulic_arm_step_sqrt_valve",
            HydraulicArmConfig::default(),
        ),
        (
            "hydraulic_arm_step_servo_valve",
            HydraulicArmConfig {
                servo_valve: Some(ServoValve::default()),
                ..Default::default()
            },
        ),
    ] {
        let mut arm = HydraulicArm::new(cfg).unwrap();
        let mut k = 0u64;
        c.bench_function(name, |b| {
            b.iter(|| {
                k += 1;
                let u = if k % 400 < 200 { 1e-4 } else { -1e-4 };
                arm.step(black_box(&[u, -u])).unwrap();
            })
        });
    }
}

criterion_group!(benches, flexible_link, hydraulic_arm);
criterion_main!(benches);
