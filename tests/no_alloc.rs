//! The adaptive step (RLS update + GPC law, the prior's dead-time check
//! with its restarts) allocates nothing after construction: checked with a
//! counting global allocator.

use gpcmod::control::adaptive::{AdaptiveGpc, AdaptiveGpcConfig, N2Schedule, N2Switch};
use gpcmod::control::gpc::GpcConfig;
use gpcmod::estimate::rls::RlsConfig;
use std::alloc::{GlobalAlloc, Layout, System};

struct Counting;

thread_local! {
    // Each test counts its own thread only: the harness allocates on
    // others, and the tests run side by side.
    static ACTIVE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    static ALLOCATIONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

fn count() {
    if ACTIVE.with(|a| a.get()) {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
    }
}

fn allocations() -> usize {
    ALLOCATIONS.with(|n| n.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: forwarding the caller's valid layout to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: ptr was allocated by System with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: ptr/layout come from this allocator; forwarded unchanged.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn adaptive_step_does_not_allocate() {
    for (order, n2, nu, schedule, t_pole) in [
        (6usize, 20usize, 1usize, None, 0.0),
        (
            10,
            100,
            3,
            Some(N2Schedule {
                n2_final: 150,
                switch: N2Switch::AfterTime { seconds: 0.2 },
            }),
            0.0,
        ),
        // The observer T = (1 − 0.8q⁻¹)⁴ on predictor and estimator.
        (6, 20, 1, None, 0.8),
    ] {
        let mut c = AdaptiveGpc::new(AdaptiveGpcConfig {
            h: 0.01,
            estimator: RlsConfig {
                order,
                forgetting: 0.99,
                ..Default::default()
            },
            gpc: GpcConfig {
                n1: 1,
                n2,
                nu,
                lambda: 0.1,
                t_pole,
                t_degree: 4,
            },
            n2_schedule: schedule,
            u_min: -10.0,
            u_max: 10.0,
            ..Default::default()
        })
        .unwrap();
        let w = vec![1.0; 200];
        let mut y = 0.0;
        let before = allocations();
        ACTIVE.with(|a| a.set(true));
        for k in 0..2000 {
            let wk = if (k / 100) % 2 == 0 { 1.0 } else { -1.0 };
            let s = c.step(y, wk, &w).unwrap();
            y = 0.9 * y + 0.05 * s.u + 0.001 * ((k % 7) as f64 - 3.0);
        }
        ACTIVE.with(|a| a.set(false));
        let after = allocations();
        assert_eq!(
            after - before,
            0,
            "order {order}, N2 {n2}, Nu {nu}: {} allocations in 2000 steps",
            after - before
        );
    }
}

#[test]
fn the_prior_dead_time_check_restarts_without_allocating() {
    // y(t) = 0.9 y(t−1) + 0.05 u(t−3): the prior is exact but for two
    // samples of dead time, which the check climbs to (two restarts).
    let mut c = AdaptiveGpc::new(AdaptiveGpcConfig {
        h: 0.01,
        estimator: RlsConfig {
            order: 1,
            theta0: Some(vec![-0.9, 0.05]),
            ..Default::default()
        },
        u_min: -10.0,
        u_max: 10.0,
        ..Default::default()
    })
    .unwrap();
    let w = vec![1.0; 200];
    let (mut y, mut u_past) = (0.0, [0.0; 3]);
    let before = allocations();
    ACTIVE.with(|a| a.set(true));
    for _ in 0..200 {
        let s = c.step(y, 1.0, &w).unwrap();
        y = 0.9 * y + 0.05 * u_past[1];
        u_past.rotate_right(1);
        u_past[0] = s.u;
    }
    ACTIVE.with(|a| a.set(false));
    let after = allocations();
    assert_eq!(c.delay(), 2);
    assert_eq!(
        after - before,
        0,
        "{} allocations in 200 steps",
        after - before
    );
}
