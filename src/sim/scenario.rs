//! Named built-in closed-loop scenarios, one per thesis figure (or figure
//! group), and MOD's acceptance rule. Their parameters are changed by key
//! through [`crate::params::set`].
//!
//! **Flexible-link tuning** (the thesis gives none): h = 0.01 s, N1 = 1,
//! N2 = 30, Nu = 1, λ = 10⁻³, classical RLS with P₀ = 10⁶ and no
//! forgetting, θ₀ from the plant family ([`EstimatorInit::PlantFamily`]),
//! setpoint a ±1 square wave of period 10 s, 10 s runs. It was chosen by a
//! scan (`cargo run --release --example tune_flexible_link`) as the setting
//! where the correct and the near over-modelled estimators track and the
//! under-modelled one diverges, as in figs 3.2, 3.7 and 3.9.
//!
//! **Hydraulic tuning**: the thesis's own (4.3.3): N1 = 1, Nu = 1, λ = 0.05,
//! N2 70 → 100 for θ₁ and 40 → 60 for θ₂, the controller working in the
//! thesis's cm of spool (so that λ means what it meant there), h = 5 ms.

use crate::control::adaptive::{AdaptiveGpcConfig, N2Schedule, N2Switch};
use crate::control::gpc::GpcConfig;
use crate::error::{Error, Result};
use crate::estimate::rls::RlsConfig;
use crate::order::machine::ModConfig;
use crate::plant::flexible_link::FlexibleLinkConfig;
use crate::plant::hydraulic_arm::{HydraulicArmConfig, ServoValve, ValveModel};
use crate::sim::{
    ClosedLoopConfig, EstimatorInit, Exchange, LoopSpec, OrderSwitch, PlantSpec, Setpoint,
};
use serde::Serialize;

/// The outcome a scenario is expected to show.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "outcome", rename_all = "lowercase")]
pub enum Expectation {
    /// Does not diverge, and every loop's RMS error over the last 2 s is below `rms_bound`.
    Tracks {
        /// Bound on the RMS tracking error (output units).
        rms_bound: f64,
    },
    /// Diverges before the end of the run.
    Diverges,
    /// Does not diverge but fails to track: some loop's RMS error over the
    /// last 2 s is above `rms_min`.
    FailsToTrack {
        /// Lower bound on the worst loop's RMS error.
        rms_min: f64,
    },
    /// Fails either way: diverges, or some loop's RMS error over the last
    /// 2 s is above `rms_min`. For runs whose failure mode changes with the
    /// last bits of the arithmetic (a chaotic, badly modelled loop).
    Fails {
        /// Lower bound on the worst loop's RMS error if it does not diverge.
        rms_min: f64,
    },
}

impl Expectation {
    /// Whether a run with `diverged` and worst-loop RMS error `rms` over the
    /// last 2 s shows this outcome.
    pub fn holds(&self, diverged: bool, rms: f64) -> bool {
        match *self {
            Expectation::Tracks { rms_bound } => !diverged && rms <= rms_bound,
            Expectation::Diverges => diverged,
            Expectation::FailsToTrack { rms_min } => !diverged && rms >= rms_min,
            Expectation::Fails { rms_min } => diverged || rms >= rms_min,
        }
    }

    /// Short name: tracks, diverges, fails to track, fails.
    pub fn outcome(&self) -> &'static str {
        match self {
            Expectation::Tracks { .. } => "tracks",
            Expectation::Diverges => "diverges",
            Expectation::FailsToTrack { .. } => "fails to track",
            Expectation::Fails { .. } => "fails",
        }
    }
}

/// The RMS tracking-error bound over the last 2 s that MOD's acceptance
/// states per plant family: 0.05 for the flexible link (5 % of its unit
/// setpoint), 0.025 rad for the hydraulic arm (5 % of its 0.5 rad step).
pub fn mod_rms_bound(plant: &PlantSpec) -> f64 {
    match plant {
        PlantSpec::HydraulicArm { .. } => ARM_RMS_BOUND,
        _ => LINK_RMS_BOUND,
    }
}

/// MOD's acceptance rule for a run of `config`: `None` if no loop runs
/// MOD; else whether the run did not diverge and every MOD loop ends at an
/// order in [plant order, plant order + 2] ([`PlantSpec::loop_orders`]) with
/// an RMS error over the last 2 s below 0.05 (flexible link) or 0.025 rad
/// (hydraulic arm).
pub fn mod_acceptance(config: &ClosedLoopConfig, summary: &crate::sim::Summary) -> Option<bool> {
    let mod_loops = config.mod_loops();
    if mod_loops.is_empty() {
        return None;
    }
    let bound = mod_rms_bound(&config.plant);
    let plant = config.plant.loop_orders();
    Some(
        !summary.diverged
            && mod_loops.iter().all(|&i| {
                let l = &summary.loops[i];
                l.final_order >= plant[i]
                    && l.final_order <= plant[i] + 2
                    && l.rms_error_last_2s <= bound
            }),
    )
}

/// A named closed-loop scenario.
#[derive(Debug, Clone, Serialize)]
pub struct Scenario {
    /// Name, after the figure it reproduces (`fig3.2`, `fig6.4-B`, …).
    pub name: &'static str,
    /// The thesis figures it covers.
    pub figures: &'static str,
    /// One line.
    pub description: &'static str,
    /// What the thesis shows.
    pub thesis: Expectation,
    /// What this simulation shows (asserted by the integration tests).
    pub ours: Expectation,
    /// Why they differ, where they do.
    pub note: &'static str,
    /// The run.
    pub config: ClosedLoopConfig,
}

const H_LINK: f64 = 0.01;
const H_ARM: f64 = 0.005;

/// The flexible-link controller for estimator order `order`.
fn link_loop(order: usize) -> LoopSpec {
    LoopSpec {
        controller: AdaptiveGpcConfig {
            h: H_LINK,
            estimator: RlsConfig {
                order,
                p0: 1e6,
                max_trace: 1e12,
                ..RlsConfig::default()
            },
            gpc: GpcConfig {
                n1: 1,
                n2: 30,
                nu: 1,
                lambda: 1e-3,
                ..GpcConfig::default()
            },
            ..AdaptiveGpcConfig::default()
        },
        setpoint: Setpoint::Square {
            amplitude: 1.0,
            period: 10.0,
            offset: 0.0,
        },
        preview: false,
        order_switches: vec![],
        init: EstimatorInit::PlantFamily,
        mod_config: None,
        selector: None,
        input_scale: 1.0,
    }
}

fn link(modes: usize, order: usize) -> ClosedLoopConfig {
    ClosedLoopConfig {
        plant: PlantSpec::FlexibleLink {
            link: FlexibleLinkConfig {
                modes,
                ..FlexibleLinkConfig::default()
            },
            h: H_LINK,
            mode_change: None,
        },
        loops: vec![link_loop(order)],
        duration: 10.0,
        noise: None,
        disturbance: None,
        divergence_factor: 10.0,
        exchange: Exchange::Immediate,
    }
}

fn link_switch(modes: usize, order: usize, at: f64, to: usize) -> ClosedLoopConfig {
    let mut c = link(modes, order);
    c.loops[0]
        .order_switches
        .push(OrderSwitch { at, order: to });
    c
}

/// The hydraulic controller of one joint at order `order`.
fn arm_loop(order: usize, n2: usize, n2_final: Option<usize>, nu: usize) -> LoopSpec {
    LoopSpec {
        controller: AdaptiveGpcConfig {
            h: H_ARM,
            estimator: RlsConfig {
                order,
                p0: 1e4,
                max_trace: 1e12,
                ..RlsConfig::default()
            },
            gpc: GpcConfig {
                n1: 1,
                n2,
                nu,
                lambda: 0.05,
                ..GpcConfig::default()
            },
            n2_schedule: n2_final.map(|n2_final| N2Schedule {
                n2_final,
                switch: N2Switch::AfterTime { seconds: 0.5 },
            }),
            u_min: -0.5,
            u_max: 0.5,
            ..AdaptiveGpcConfig::default()
        },
        setpoint: Setpoint::Square {
            amplitude: 0.5,
            period: 10.0,
            offset: 0.0,
        },
        preview: false,
        order_switches: vec![],
        init: EstimatorInit::PlantFamily,
        mod_config: None,
        selector: None,
        input_scale: 0.01,
    }
}

fn arm(
    arm: HydraulicArmConfig,
    orders: [usize; 2],
    n2: [(usize, Option<usize>); 2],
    nu: usize,
) -> ClosedLoopConfig {
    ClosedLoopConfig {
        plant: PlantSpec::HydraulicArm { arm },
        loops: vec![
            arm_loop(orders[0], n2[0].0, n2[0].1, nu),
            arm_loop(orders[1], n2[1].0, n2[1].1, nu),
        ],
        duration: 10.0,
        noise: None,
        disturbance: None,
        divergence_factor: 10.0,
        exchange: Exchange::Immediate,
    }
}

const THESIS_N2: [(usize, Option<usize>); 2] = [(70, Some(100)), (40, Some(60))];

fn step_setpoints(mut c: ClosedLoopConfig, amplitude: f64) -> ClosedLoopConfig {
    for l in &mut c.loops {
        l.setpoint = Setpoint::Step {
            amplitude,
            start: 0.0,
            offset: 0.0,
        };
    }
    c
}

/// MOD on loop `index` with `m`.
fn with_mod(mut c: ClosedLoopConfig, index: usize, m: ModConfig) -> ClosedLoopConfig {
    c.loops[index].mod_config = Some(m);
    c
}

/// The servovalve arm under MOD (ours): both loops from order 3 with
/// DUM = 2 (a servovalve adds a second-order lag) and an estimator that
/// forgets (λ = 0.98): a nonlinear arm's local linear model moves with its
/// operating point, and without forgetting the adaptive loops limit-cycle
/// even at the correct order (docs/mod.md). A forgetting estimator's P
/// grows on every quiet stretch up to the windup bound, 10¹⁰ here: at the
/// default 10¹², 4.5 s of settled tracking wind it up so far that a 10 %
/// load step throws θ to a model whose 100-step response overflows
/// (docs/gpc.md, windup guard).
fn servo_from_3() -> ClosedLoopConfig {
    let servo = HydraulicArmConfig {
        servo_valve: Some(ServoValve::default()),
        ..HydraulicArmConfig::default()
    };
    let mut c = step_setpoints(arm(servo, [3, 3], THESIS_N2, 1), 0.5);
    for l in &mut c.loops {
        l.controller.estimator.forgetting = 0.98;
        l.controller.estimator.max_trace = 1e10;
        l.mod_config = Some(hy(|m| m.dum = 2));
    }
    c
}

/// The flexible link under MOD: a unit step, as in chapter 6.
fn link_mod(modes: usize, order: usize, m: Option<ModConfig>) -> ClosedLoopConfig {
    let mut c = step_setpoints(link(modes, order), 1.0);
    c.loops[0].mod_config = m;
    c
}

/// The 1-mode link gaining its second mode at 5 s, MOD on from order 4.
fn mode_appears() -> ClosedLoopConfig {
    let mut c = link(1, 4);
    if let PlantSpec::FlexibleLink { mode_change, .. } = &mut c.plant {
        *mode_change = Some(crate::plant::flexible_link::ModeChange { at: 5.0, modes: 2 });
    }
    c.loops[0].mod_config = fl(|_| {});
    c.divergence_factor = 100.0;
    c
}

fn fl(f: impl FnOnce(&mut ModConfig)) -> Option<ModConfig> {
    let mut m = ModConfig::flexible_link();
    f(&mut m);
    Some(m)
}

fn hy(f: impl FnOnce(&mut ModConfig)) -> ModConfig {
    let mut m = ModConfig::hydraulic();
    f(&mut m);
    m
}

/// RMS tracking-error bounds over the last 2 s: 5 % of the link's unit
/// setpoint and of the arm's 0.5 rad step.
const LINK_RMS_BOUND: f64 = 0.05;
const ARM_RMS_BOUND: f64 = 0.025;
const TRACKS_LINK: Expectation = Expectation::Tracks {
    rms_bound: LINK_RMS_BOUND,
};
const TRACKS_ARM: Expectation = Expectation::Tracks {
    rms_bound: ARM_RMS_BOUND,
};

/// A scenario from its parts (shorthand for the tables below).
fn scenario(
    name: &'static str,
    figures: &'static str,
    description: &'static str,
    thesis: Expectation,
    ours: Expectation,
    note: &'static str,
    config: ClosedLoopConfig,
) -> Scenario {
    Scenario {
        name,
        figures,
        description,
        thesis,
        ours,
        note,
        config,
    }
}

/// Every built-in scenario.
pub fn builtin() -> Vec<Scenario> {
    let nonlinear = HydraulicArmConfig::default();
    let linear = HydraulicArmConfig {
        valve: ValveModel::Linear,
        ..HydraulicArmConfig::default()
    };
    let servo = HydraulicArmConfig {
        servo_valve: Some(ServoValve::default()),
        ..HydraulicArmConfig::default()
    };
    let s = scenario;
    vec![
        s("fig3.2", "3.2–3.6", "2-mode link, 6th-order estimator (correct): tracks the ±1 square wave", TRACKS_LINK, TRACKS_LINK, "", link(2, 6)),
        s("fig3.7", "3.7", "2-mode link, 4th-order estimator (under-modelled): unstable", Expectation::Diverges, Expectation::Diverges, "", link(2, 4)),
        s(
            "fig3.8",
            "3.8",
            "1-mode link, 10th-order estimator (over-modelled by 6)",
            Expectation::Diverges,
            TRACKS_LINK,
            "The thesis shows a diverging 14 rad/s oscillation. Here the over-parametrised estimator, started from the 4-mode model, stays in the set of parameters that fit the closed-loop data and the loop tracks, for every tuning scanned (docs/thesis-errata.md, S1).",
            link(1, 10),
        ),
        s("fig3.9", "3.9", "2-mode link, 8th-order estimator (over-modelled by 2): tracks", TRACKS_LINK, TRACKS_LINK, "", link(2, 8)),
        s(
            "fig3.11",
            "3.11, 3.12, 3.17",
            "2-mode link, estimator switched from order 6 to 4 at 5 s: unstable after the switch",
            Expectation::Diverges,
            TRACKS_LINK,
            "The thesis's loop goes unstable after the switch. Here the estimator keeps a₁..a₄, b₁..b₄ of the converged 6th-order model (Rls::resize) and re-adapts during the setpoint step at 5 s; J jumps by 20 orders of magnitude but the loop keeps tracking (S2).",
            link_switch(2, 6, 5.0, 4),
        ),
        s("fig3.13", "3.13, 3.14, 3.18", "2-mode link, estimator switched from order 4 to 6 at 0.1 s: converges", TRACKS_LINK, TRACKS_LINK, "", link_switch(2, 4, 0.1, 6)),
        s(
            "fig3.15",
            "3.15, 3.16, 3.19",
            "2-mode link, estimator switched from order 4 to 6 at 0.2 s: converges, later",
            TRACKS_LINK,
            Expectation::Diverges,
            "Here the under-modelled loop diverges within 0.14 s (fig3.7), before the switch at 0.2 s; the thesis's diverged more slowly (S3).",
            link_switch(2, 4, 0.2, 6),
        ),
        s("fig5.4", "5.4, 5.5", "cost function, 2-mode link, order 6 (correct)", TRACKS_LINK, TRACKS_LINK, "", link(2, 6)),
        s("fig5.6", "5.6", "cost function, 2-mode link, order 4 (under)", Expectation::Diverges, Expectation::Diverges, "", link(2, 4)),
        s(
            "fig5.7",
            "5.7",
            "cost function, 2-mode link, order 2 (under)",
            Expectation::Diverges,
            Expectation::FailsToTrack { rms_min: 0.05 },
            "The rigid-body estimator does not diverge here: J rises to ~1 (the under-modelling signature) and the output oscillates about the setpoint with an RMS error of ~0.06 (S4).",
            link(2, 2),
        ),
        s("fig5.8", "5.8", "cost function, 2-mode link, order 8 (over by 2)", TRACKS_LINK, TRACKS_LINK, "", link(2, 8)),
        s("fig5.9", "5.9", "cost function, 2-mode link, order 10 (over by 4): J keeps rising", TRACKS_LINK, TRACKS_LINK, "", link(2, 10)),
        s("fig5.10", "5.10", "cost function, 1-mode link, order 4 (correct)", TRACKS_LINK, TRACKS_LINK, "", link(1, 4)),
        s(
            "fig5.11",
            "5.11, 5.12",
            "1-mode link, order 2 (under): unstable",
            Expectation::Diverges,
            TRACKS_LINK,
            "The rigid-body estimator tracks the 1-mode link here: its mode (535 rad/s, hub-coupled) aliases and barely shows at the samples; J settles at 4e-4 instead of 1e-27 (S4).",
            link(1, 2),
        ),
        s("fig5.13", "5.13", "cost function, 1-mode link, order 6 (over by 2)", TRACKS_LINK, TRACKS_LINK, "", link(1, 6)),
        s(
            "fig5.14",
            "5.14",
            "cost function, 1-mode link, order 8 (over by 4)",
            Expectation::Diverges,
            TRACKS_LINK,
            "The thesis's J grows to 1e-1 by 5 s and the loop goes unstable; here the loop tracks (as fig3.8, S1).",
            link(1, 8),
        ),
        s("fig5.15", "5.15", "cost function, 1-mode link, order 10 (over by 6)", Expectation::Diverges, TRACKS_LINK, "As fig3.8 (S1).", link(1, 10)),
        s("fig4.4", "4.4–4.7", "hydraulic arm, nonlinear valves, order 3 both links, N2 70→100 / 40→60, Nu = 1, λ = 0.05", TRACKS_ARM, TRACKS_ARM, "", arm(nonlinear.clone(), [3, 3], THESIS_N2, 1)),
        s("fig4.8", "4.8, 4.9", "hydraulic arm with linearised valves (4.11/4.12), same tuning", TRACKS_ARM, TRACKS_ARM, "", arm(linear.clone(), [3, 3], THESIS_N2, 1)),
        s("fig4.10-A", "4.10 (upper)", "hydraulic arm, constant setpoint, N2 schedule 70→100 / 40→60", TRACKS_ARM, TRACKS_ARM, "", step_setpoints(arm(nonlinear.clone(), [3, 3], THESIS_N2, 1), 0.5)),
        s(
            "fig4.10-B",
            "4.10 (lower)",
            "hydraulic arm, constant setpoint, N2 fixed at 100 / 70: slower",
            TRACKS_ARM,
            Expectation::Diverges,
            "In consistent units the joints are lightly damped hydraulic resonances (errata H7); with the long horizon from the start the adaptation runs away within 0.5 s (S5).",
            step_setpoints(arm(nonlinear.clone(), [3, 3], [(100, None), (70, None)], 1), 0.5),
        ),
        s("fig4.11", "4.11", "hydraulic arm, N2 = 50 / 20 (faster, more overshoot)", TRACKS_ARM, TRACKS_ARM, "", arm(nonlinear.clone(), [3, 3], [(50, None), (20, None)], 1)),
        s("fig4.12", "4.12", "hydraulic arm, N2 = 200 / 200 (slow)", TRACKS_ARM, TRACKS_ARM, "", arm(nonlinear.clone(), [3, 3], [(200, None), (200, None)], 1)),
        s("fig4.13", "4.13", "hydraulic arm, Nu = 3", TRACKS_ARM, Expectation::Diverges, "Nu = 3 drives the spool to its limits from the first sample and the estimator blows up within 20 ms (S5).", arm(nonlinear.clone(), [3, 3], THESIS_N2, 3)),
        s("fig4.14", "4.14", "hydraulic arm, Nu = 10", TRACKS_ARM, Expectation::Diverges, "As fig4.13 (S5).", arm(nonlinear.clone(), [3, 3], THESIS_N2, 10)),
        s("fig5.16", "5.16, 5.17", "cost function, linearised hydraulic arm, order 3 both, step", TRACKS_ARM, TRACKS_ARM, "", step_setpoints(arm(linear, [3, 3], THESIS_N2, 1), 0.5)),
        s("fig5.18", "5.18", "cost function, nonlinear hydraulic arm, order 3 both, step", TRACKS_ARM, TRACKS_ARM, "", step_setpoints(arm(nonlinear.clone(), [3, 3], THESIS_N2, 1), 0.5)),
        s("fig5.19", "5.19, 5.20", "hydraulic arm, link 1 under-modelled (order 2), link 2 order 3", Expectation::FailsToTrack { rms_min: 0.05 }, Expectation::FailsToTrack { rms_min: 0.05 }, "", step_setpoints(arm(nonlinear.clone(), [2, 3], THESIS_N2, 1), 0.5)),
        s("fig5.21", "5.21", "hydraulic arm, both links over-modelled (order 4): J grows moderately", TRACKS_ARM, TRACKS_ARM, "", step_setpoints(arm(nonlinear, [4, 4], THESIS_N2, 1), 0.5)),
        s(
            "fig5.22",
            "5.22, 5.23",
            "hydraulic arm with servovalves (order 5), order 3 estimators: θ₁ misses its setpoint",
            Expectation::FailsToTrack { rms_min: 0.05 },
            Expectation::Diverges,
            "Under-modelled by the servovalve's two states, the loop here diverges (at 1.7 s) rather than settling off its setpoint (S5).",
            step_setpoints(arm(servo, [3, 3], THESIS_N2, 1), 0.5),
        ),
    ]
    .into_iter()
    .chain(chapter6())
    .collect()
}

/// Chapter 6: MOD on the flexible link (6.1.1) and the hydraulic arm (6.1.2).
fn chapter6() -> Vec<Scenario> {
    let s = scenario;
    let nonlinear = HydraulicArmConfig::default();
    let arm_step =
        |orders: [usize; 2]| step_setpoints(arm(nonlinear.clone(), orders, THESIS_N2, 1), 0.5);
    let long = |mut c: ClosedLoopConfig, d: f64| {
        c.duration = d;
        c
    };
    vec![
        s("fig6.2-A", "6.2, 6.3 (A)", "2-mode link started at order 2, MOD off", Expectation::Diverges,
            TRACKS_LINK,
            "On a unit step the rigid-body estimator rides out the aliased modes (RMS 0.01, J ≈ 0.5; S4).", link_mod(2, 2, None)),
        s("fig6.2-B", "6.2, 6.3 (B)", "2-mode link started at order 2, MOD on (flexible-link preset)", TRACKS_LINK,
            TRACKS_LINK,
            "MOD goes 2 → 4 at 0.09 s (J) and 4 → 6 at 0.59 s (the least-squares look-ahead: V₄ = 4.7e-8, V₆ = 8e-30 on the step transient) and tracks. One mode pair of the 2-mode link nearly cancels against a zero pair at h = 0.01 s (|p − z| = 0.0025): after the transient an order-4 model predicts as well as order 6, so J alone stopped at 4 (docs/mod.md, status).", link_mod(2, 2, fl(|_| {}))),
        s("fig6.2-C", "6.2, 6.3 (C)", "as B with more settling time after an increase and J_ZO = J̇_ZO = 1e-7", TRACKS_LINK,
            TRACKS_LINK,
            "As fig6.2-B: 2 → 4 → 6, the second change at the end of the longer wait (docs/mod.md, status).", link_mod(2, 2, fl(|m| {
            m.nudt = 100;
            m.j_zo = 1e-7;
            m.jdot_zo = 1e-7;
        }))),
        s(
            "fig6.4-A",
            "6.4–6.7 (A)",
            "2-mode link started at order 4, MOD off",
            Expectation::Diverges,
            TRACKS_LINK,
            "With chapter 6's divergence bound of 100 × the setpoint the under-modelled loop swings out (beyond fig3.7's bound of 10 ×) and then re-adapts and tracks at order 4; MOD's runs (B, C) are compared on this same bound.",
            link_mod(2, 4, None),
        ),
        s("fig6.4-B", "6.4–6.7 (B)", "2-mode link started at order 4, MOD on, DOM = 2, J_ZO = J̇_ZO = 1e-5", TRACKS_LINK,
            TRACKS_LINK,
            "MOD goes 4 → 2 → 4 → 6 (the last by the least-squares look-ahead) and the loop tracks with a 6 % overshoot (the thesis: 27 %) (docs/mod.md, status).", link_mod(2, 4, fl(|m| {
            m.dom = 2;
            m.j_zo = 1e-5;
            m.jdot_zo = 1e-5;
        }))),
        s("fig6.4-C", "6.4–6.7 (C)", "2-mode link started at order 4, MOD on, DOM = 2, DUM = 6, J_RO = J̇_RO = 1e-9", TRACKS_LINK,
            TRACKS_LINK,
            "", link_mod(2, 4, fl(|m| {
            m.dom = 2;
            m.dum = 6;
            m.j_ro = 1e-9;
            m.jdot_ro = 1e-9;
        }))),
        s("fig6.8-A", "6.8, 6.9 (A)", "2-mode link from order 4, DUM = 6, DOM = 2, long NUDT (2 s)", TRACKS_LINK,
            TRACKS_LINK,
            "", link_mod(2, 4, fl(|m| {
            m.dum = 6;
            m.dom = 2;
            m.nudt = 200;
        }))),
        s("fig6.8-B", "6.8, 6.9 (B)", "as A with a shorter NUDT (0.5 s)", TRACKS_LINK,
            TRACKS_LINK,
            "Tracks, at order 6 (4 → 2 → 8 → 6: the window over-modelling test takes 8 to 6 at 1.07 s); with the thesis's decisions (mod.preset=thesis) at 8 (4 → 2 → 8).", link_mod(2, 4, fl(|m| {
            m.dum = 6;
            m.dom = 2;
        }))),
        s("fig6.8-C", "6.8, 6.9 (C)", "2-mode link from order 4, DUM = 2, DOM = 2", TRACKS_LINK,
            TRACKS_LINK,
            "Tracks, at order 6 (4 → 2 → 4 → 6, as fig6.4-B).", link_mod(2, 4, fl(|m| m.dom = 2))),
        s("fig6.10-A", "6.10, 6.11 (A)", "1-mode link started at order 2, MOD off", Expectation::Diverges, TRACKS_LINK, "As fig5.11 (S4).", link_mod(1, 2, None)),
        s("fig6.10-B", "6.10, 6.11 (B)", "1-mode link started at order 2, MOD on, DUM = 6 (to 8, then down)", TRACKS_LINK,
            TRACKS_LINK,
            "The thesis goes 2 → 8 and down to 4; here the least-squares look-ahead at 0.59 s finds order 4 the first to explain the step transient (V₄ = 7e-29) and goes 2 → 4 directly, within DUM = 6. Without the look-ahead MOD raised the order to 8 at 2.5 s (under-modelling after T_C) and stayed there (docs/mod.md).", link_mod(1, 2, fl(|m| m.dum = 6))),
        s("fig6.10-C", "6.10, 6.11 (C)", "1-mode link started at order 2, MOD on, DUM = 4", TRACKS_LINK,
            TRACKS_LINK,
            "As fig6.10-B: 2 → 4 at 0.59 s.", link_mod(1, 2, fl(|m| m.dum = 4))),
        s("fig6.12-A", "6.12, 6.13 (A)", "1-mode link started at order 10, MOD on, DOM = 4", TRACKS_LINK, TRACKS_LINK, "", link_mod(1, 10, fl(|m| m.dom = 4))),
        s("fig6.12-B", "6.12, 6.13 (B)", "1-mode link from order 10, DOM = 2, T_Cmax = 2.5 s, J_RO = J̇_RO = 1e-6", TRACKS_LINK,
            TRACKS_LINK,
            "MOD goes 10 → 8, then to the plant's 4 at 0.59 s on the window over-modelling test (V_4 within the noise level of V_8). With the thesis's decisions (mod.preset=thesis) 10 → 8, then to 6 at 1.9 s when the order-8 model, at T_C, shows four pole–zero pairs within 1e-3 (over-parametrised; docs/mod.md).", link_mod(1, 10, fl(|m| {
            m.dom = 2;
            m.t_c_max = 2.5;
            m.j_ro = 1e-6;
            m.jdot_ro = 1e-6;
        }))),
        s("fig6.12-C", "6.12, 6.13 (C)", "1-mode link from order 10, T_Cmax = 1.5 s, J_RO = J̇_RO = 1e-9", TRACKS_LINK,
            TRACKS_LINK,
            "MOD goes 10 → 9, to 4 at 0.59 s on the window over-modelling test, 4 → 3 by the rise-phase guard (J_RO = 1e-9) and back to 4 by the look-ahead at 1.88 s. With the thesis's decisions (mod.preset=thesis) 10 → 9, 9 → 8 at 2.0 s on one pole–zero pair of the estimated model, then 8 → 7 → 6 by the rise-phase guard (docs/mod.md).", link_mod(1, 10, fl(|m| {
            m.t_c_max = 1.5;
            m.j_ro = 1e-9;
            m.jdot_ro = 1e-9;
        }))),
        s("fig6.14-A", "6.14–6.17 (A)", "hydraulic arm, link 1 started at order 2, MOD off", Expectation::FailsToTrack { rms_min: 0.05 }, Expectation::FailsToTrack { rms_min: 0.05 }, "", arm_step([2, 3])),
        s("fig6.14-B", "6.14–6.17 (B)", "hydraulic arm, link 1 from order 2, MOD on, DUM = DOM = 1", TRACKS_ARM,
            TRACKS_ARM,
            "Link 1 goes 2 → 3 at 0.32 s (runaway guard: the input held at its limit while |w − y| grew) and tracks at the plant's 3. With the thesis's decisions (mod.preset=thesis) also 3 → 4 at 1.08 s (an over indication read as under, the input at its limit in 96 % of the epoch; the noise estimate's floor silences it); with neither input-limit rule it ends at 2 (2 → 1 → 2), one under the plant's 3 (docs/mod.md).", with_mod(arm_step([2, 3]), 0, hy(|_| {}))),
        s(
            "fig6.14-C",
            "6.14–6.17 (C)",
            "hydraulic arm, link 1 from order 2, MOD on, DUM = DOM = 2 (to 4, then down)",
            TRACKS_ARM,
            TRACKS_ARM,
            "MOD takes link 1 from 2 to 4 at 0.32 s, as the thesis does (runaway guard; without it at 0.44 s, on a rise-phase over indication read as under), and stays there: one above the plant's 3 (the thesis then goes down). With neither input-limit rule: 2 → 1 → 3.",
            with_mod(arm_step([2, 3]), 0, hy(|m| {
                m.dum = 2;
                m.dom = 2;
            })),
        ),
        s("fig6.18-A", "6.18, 6.19 (A)", "hydraulic arm, link 2 over-modelled (order 5), MOD off", Expectation::FailsToTrack { rms_min: 0.05 },
            TRACKS_ARM,
            "Here the order-5 estimator on link 2 tracks; the thesis's θ₁ does not (coupling).", arm_step([3, 5])),
        s(
            "fig6.18-B",
            "6.18, 6.19 (B)",
            "hydraulic arm, link 2 from order 2, MOD on, DUM = 3 (to 5, then down)",
            TRACKS_ARM,
            TRACKS_ARM,
            "MOD takes link 2 from 2 to 5 at 0.115 s, as the thesis does, on a rise-phase over indication read as under (the input at its limit in 71 % of the epoch), and stays at 5, two above the plant's order; the loops track (the thesis: 2 → 5 → 3). Without that rule: 2 → 1 → 4 by 0.92 s.",
            with_mod(arm_step([3, 2]), 1, hy(|m| m.dum = 3)),
        ),
        s("fig6.18-C", "6.18, 6.19 (C)", "hydraulic arm, link 2 from order 5, MOD on", TRACKS_ARM, TRACKS_ARM, "", with_mod(arm_step([3, 5]), 1, hy(|_| {}))),
        s("fig6.20", "6.20", "as fig6.18-B over 30 s: the corrected order persists", TRACKS_ARM,
            TRACKS_ARM,
            "As fig6.18-B over 30 s: link 2 stays at order 5 from 0.115 s on and both loops track.", long(with_mod(arm_step([3, 2]), 1, hy(|m| m.dum = 3)), 30.0)),
        s("link3-from-2", "beyond the thesis", "3-mode link started at order 2, MOD on", TRACKS_LINK,
            TRACKS_LINK,
            "MOD goes 2 → 4 (J), then 4 → 6 → 8 by the least-squares look-ahead (the step transient needs order 8: V₆ = 1.6e-7, V₈ = 1e-28), and tracks (RMS 5e-10); two of the three mode pairs nearly cancel at the samples, so J alone ended at 2 (docs/mod.md, status).", link_mod(3, 2, fl(|_| {}))),
        s(
            "mode-appears-at-5s",
            "beyond the thesis",
            "1-mode link (order 4) that gains a second mode (order 6) at 5 s, started at order 4, MOD on; square setpoint (steps at 0 and 5 s)",
            TRACKS_LINK,
            TRACKS_LINK,
            "The new mode's error re-opens MOD's converged epoch, and the least-squares look-ahead on the new window takes it 4 → 6 at 5.51 s, the 2-mode link's order; the loop tracks (RMS 2e-6). With the thesis's decisions (mod.preset=thesis) it goes 4 → 3 at 5.03 s on J ≥ J_ZO first, then 3 → 5 → 6 by 6.03 s (docs/mod.md, status).",
            mode_appears(),
        ),
        s(
            "servo-from-3",
            "beyond the thesis",
            "hydraulic arm with servovalves (order 5), both links started at order 3, MOD on (DUM = 2; RLS forgetting 0.98)",
            TRACKS_ARM,
            TRACKS_ARM,
            "Both links go 3 → 5 (link 1 on the runaway guard, link 2 on an over indication read as under; DUM = 2 for the servovalve's second-order lag) and track to 2e-6 rad. The controller forgets (λ = 0.98, chosen with MOD off at the correct order 5, where 0.97–0.985 track and the thesis's 1 limit-cycles at RMS 0.057): with the thesis's arm tuning (`--set estimator.forgetting=1 mod.dum=1`) both links end at 4, one under the plant's 5, RMS 0.0058 and 0.0087 (docs/mod.md, status).",
            servo_from_3(),
        ),
    ]
    .into_iter()
    .map(|mut sc| {
        // The thesis's MOD runs overshoot by up to several hundred percent
        // before the order is corrected (6.1.1); only call a run diverged
        // beyond 100 × the setpoint.
        sc.config.divergence_factor = 100.0;
        sc
    })
    .collect()
}

/// The scenario called `name`.
pub fn find(name: &str) -> Result<Scenario> {
    builtin()
        .into_iter()
        .find(|s| s.name == name)
        .ok_or_else(|| {
            Error::invalid(
                "scenario",
                name,
                format!(
                    "unknown; built-ins: {}",
                    builtin()
                        .iter()
                        .map(|s| s.name)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })
}
