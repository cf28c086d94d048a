//! The FMUs through the C ABI (targets: `fmi2DoStep` and `fmi3DoStep` of
//! GpcMod, order 6 / N2 20 / Nu 1, ≤ 1.2× the native adaptive step; a 10 s GpcMod +
//! FlexibleLink loop from the Rust libloading master ≤ 10 ms).
//!
//! Needs the release cdylib beside the bench binary, which `cargo bench`
//! builds (`target/release/deps/libgpcmod.so`).

mod common;

use criterion::{criterion_group, criterion_main, Criterion};
use gpcmod::control::adaptive::{AdaptiveGpc, AdaptiveGpcConfig};
use gpcmod::fmi::ffi::import::Library;
use gpcmod::fmi::ffi::import3::Library3;
use gpcmod::fmi::master::{self, Algorithm};
use gpcmod::fmi::models::gpc_mod;
use gpcmod::fmi::setup::cosim_setup;
use gpcmod::plant::flexible_link::{FlexibleLink, FlexibleLinkConfig};
use gpcmod::plant::Plant;
use gpcmod::sim::scenario;
use std::hint::black_box;

fn controller_config() -> AdaptiveGpcConfig {
    common::controller_config(6, 20, 1)
}

fn link() -> FlexibleLink {
    FlexibleLink::new(&FlexibleLinkConfig::default(), 0.01).unwrap()
}

/// A square setpoint keeps the loop excited for millions of samples.
fn setpoint(k: u64) -> f64 {
    if (k / 300) % 2 == 0 {
        0.1
    } else {
        -0.1
    }
}

/// The controller's Integer and Boolean parameters in the step benches
/// (order 6, N2 20, Nu 1; MOD and probing off), set through either ABI.
const COUNTS: [(&str, i32); 3] = [("order0", 6), ("N2", 20), ("Nu", 1)];
const FLAGS: [(&str, bool); 2] = [("modEnabled", false), ("probing", false)];

fn do_step(c: &mut Criterion) {
    let lib = Library::load(&master::find_fresh_library().unwrap()).unwrap();

    let mut ctrl = AdaptiveGpc::new(controller_config()).unwrap();
    let mut plant = link();
    let w = vec![0.0; 20];
    let mut wf = w.clone();
    let mut y = [0.0; 4];
    let mut k = 0u64;
    c.bench_function("native_adaptive_step_order6_n2_20_nu1", |b| {
        b.iter(|| {
            k += 1;
            plant.outputs(&mut y);
            wf.iter_mut().for_each(|x| *x = setpoint(k));
            let s = ctrl.step(black_box(y[0]), setpoint(k), &wf).unwrap();
            plant.step(&[s.u]).unwrap();
        })
    });

    let spec = gpc_mod::spec();
    let mut slave = lib.instantiate("bench", &spec.guid, None, false).unwrap();
    let cfg = controller_config();
    assert_eq!(slave.setup_experiment(0.0, None), 0);
    assert_eq!(slave.enter_initialization_mode(), 0);
    let reals = [
        ("P0", cfg.estimator.p0),
        ("maxTrace", cfg.estimator.max_trace),
        ("lambda", cfg.gpc.lambda),
        ("uMin", cfg.u_min),
        ("uMax", cfg.u_max),
    ];
    for (n, v) in reals {
        assert_eq!(slave.set_real(&[spec.vr(n)], &[v]), 0);
    }
    let (counts, flags) = (
        COUNTS.map(|(n, _)| spec.vr(n)),
        FLAGS.map(|(n, _)| spec.vr(n)),
    );
    assert_eq!(slave.set_integer(&counts, &COUNTS.map(|(_, v)| v)), 0);
    assert_eq!(slave.set_boolean(&flags, &FLAGS.map(|(_, v)| v)), 0);
    assert_eq!(slave.exit_initialization_mode(), 0);
    let (w_vr, y_vr, u_vr) = (spec.vr("w"), spec.vr("y"), spec.vr("u"));
    let mut plant = link();
    let mut u = [0.0];
    let mut k = 0u64;
    c.bench_function("fmi2DoStep_gpcmod_order6_n2_20_nu1", |b| {
        b.iter(|| {
            plant.outputs(&mut y);
            slave.set_real(&[w_vr, y_vr], &[setpoint(k), black_box(y[0])]);
            slave.do_step(k as f64 * 0.01, 0.01);
            slave.get_real(&[u_vr], &mut u);
            plant.step(&u).unwrap();
            k += 1;
        })
    });
    drop(slave);

    // The same controller through the FMI 3 ABI.
    let lib3 = Library3::load(&master::find_fresh_library().unwrap()).unwrap();
    let mut slave = lib3.instantiate("bench", &spec.token3, false).unwrap();
    assert_eq!(slave.enter_initialization_mode(0.0, None), 0);
    for (n, v) in reals {
        assert_eq!(slave.set_float64(&[spec.vr(n)], &[v]), 0);
    }
    assert_eq!(slave.set_int32(&counts, &COUNTS.map(|(_, v)| v)), 0);
    assert_eq!(slave.set_boolean(&flags, &FLAGS.map(|(_, v)| v)), 0);
    assert_eq!(slave.exit_initialization_mode(), 0);
    let mut plant = link();
    let mut k = 0u64;
    c.bench_function("fmi3DoStep_gpcmod_order6_n2_20_nu1", |b| {
        b.iter(|| {
            plant.outputs(&mut y);
            slave.set_float64(&[w_vr, y_vr], &[setpoint(k), black_box(y[0])]);
            slave.do_step(k as f64 * 0.01, 0.01);
            slave.get_float64(&[u_vr], &mut u);
            plant.step(&u).unwrap();
            k += 1;
        })
    });
    drop(slave);

    let s = scenario::find("fig6.4-B").unwrap();
    let setup = cosim_setup(&s.config).unwrap();
    c.bench_function("fmi_closed_loop_gpcmod_flexible_link_10s", |b| {
        b.iter(|| master::run(&lib, &setup, &s.config, Algorithm::GaussSeidel).unwrap())
    });
}

/// A HydraulicArm step alone, and right after a GpcMod step in the same
/// thread (masters step many FMUs in one thread): the arm's SSE code must
/// not pay for the controller's wide vector registers.
fn interleaved(c: &mut Criterion) {
    let lib = Library::load(&master::find_fresh_library().unwrap()).unwrap();
    let arm_spec = gpcmod::fmi::models::hydraulic_arm::spec();
    let mut arm = lib.instantiate("arm", &arm_spec.guid, None, false).unwrap();
    assert_eq!(arm.setup_experiment(0.0, None), 0);
    assert_eq!(arm.enter_initialization_mode(), 0);
    assert_eq!(arm.set_real(&[arm_spec.vr("inputScale")], &[0.01]), 0);
    assert_eq!(arm.exit_initialization_mode(), 0);
    let spec = gpc_mod::spec();
    let mut ctrl = lib.instantiate("ctrl", &spec.guid, None, false).unwrap();
    assert_eq!(ctrl.setup_experiment(0.0, None), 0);
    assert_eq!(ctrl.enter_initialization_mode(), 0);
    assert_eq!(
        ctrl.set_real(
            &[spec.vr("h"), spec.vr("uMin"), spec.vr("uMax")],
            &[0.005, -0.5, 0.5]
        ),
        0
    );
    assert_eq!(
        ctrl.set_integer(&[spec.vr("order0"), spec.vr("orderMin")], &[3, 1]),
        0
    );
    assert_eq!(ctrl.exit_initialization_mode(), 0);
    let (xv1, theta1) = (arm_spec.vr("xv1"), arm_spec.vr("theta1"));
    let (w, y, u) = (spec.vr("w"), spec.vr("y"), spec.vr("u"));
    let (mut th, mut uv) = ([0.0], [0.0]);
    let mut t_arm = 0.0;
    let mut t_ctrl = 0.0;
    let h = 0.005;
    c.bench_function("fmi2DoStep_hydraulic_arm_alone", |b| {
        b.iter(|| {
            arm.set_real(&[xv1], &[black_box(0.0)]);
            arm.do_step(t_arm, h);
            t_arm += h;
        })
    });
    c.bench_function("fmi2DoStep_gpcmod_then_hydraulic_arm", |b| {
        b.iter(|| {
            arm.get_real(&[theta1], &mut th);
            ctrl.set_real(&[w, y], &[0.5, th[0]]);
            ctrl.do_step(t_ctrl, h);
            t_ctrl += h;
            ctrl.get_real(&[u], &mut uv);
            arm.set_real(&[xv1], &[black_box(0.0)]);
            arm.do_step(t_arm, h);
            t_arm += h;
        })
    });
    c.bench_function("fmi2DoStep_gpcmod_alone_for_arm", |b| {
        b.iter(|| {
            ctrl.set_real(&[w, y], &[0.5, black_box(th[0])]);
            ctrl.do_step(t_ctrl, h);
            t_ctrl += h;
            ctrl.get_real(&[u], &mut uv);
        })
    });
}

criterion_group!(benches, do_step, interleaved);
criterion_main!(benches);
