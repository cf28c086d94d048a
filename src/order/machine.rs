//! MOD — on-line Model Order Determination (thesis 5.4, 6.1):
//! N(t) = N(t−1) + ΔN(J, J̇, t_order, T_U, T_C, NDT) (eq. 5.28).
//!
//! The thesis's ΔN table did not survive; this is the decision logic
//! reconstructed from 5.4, 6.1 step 2 and the narrated cases of 6.1.1/6.1.2
//! as a small explicit state machine (diagram and rationale in
//! `docs/mod.md`):
//!
//! ```text
//!            order change                    K_wait consecutive indications
//!   ┌──────────────────────────┐        ┌──────────────────────────────┐
//!   ▼                          │        │                              ▼
//! Settling ──NUDT/NODT──▶ Watching ──indication──▶ Pending(kind, k) ──accept──▶ ΔN = +DUM / −DOM
//!                           │   ▲                       │ indication changes/stops
//!                           │   └───────────────────────┘
//!                           └──correct at t ≥ T_C──▶ Converged ──indication──▶ Pending
//! ```
//!
//! Guards, with t = t_order and J, J̇ the estimator cost accumulated over the
//! current epoch (eq. 5.1, 5.29). An epoch starts at the beginning and at
//! the end of each post-change wait (NUDT/NODT): t_order and J restart there,
//! so the transient of the change itself does not count against the new
//! order (the thesis restarts t_order "in every change" and waits NDT steps
//! "for convergence"; where exactly J restarts it does not say).
//!
//! - **under-modelling** (t ≤ T_U, or any t once converged): J ≥ J_RU and J̇ ≥ J̇_RU;
//!   after T_C (ours, `under_after_t_c`): J ≥ J_RU and J̇ > max(J̇_Zm, J̇_Znl);
//! - **over-modelling**, rise phase (t < T_C): J ≥ J_RO and J̇ ≥ J̇_RO;
//!   zero-slope phase (t ≥ T_C): J ≥ J_ZO and J̇ ≥ J̇_ZO;
//! - **a converged loop's rise is the plant's** (ours, with the noise
//!   estimate on): a zero-slope over indication once correct modelling is
//!   verified re-opens the epoch instead of −DOM — J restarts, the J rules'
//!   over indications are not acted on in it, and the look-ahead judges its
//!   window once it holds NODT new samples;
//! - **correct**, t ≥ T_C: J ≤ max(J_Zm, J_Znl) and J̇ ≤ max(J̇_Zm, J̇_Znl) → Converged;
//! - **over read as under** (ours, `over_saturation_limit`): an over
//!   indication accepted while the applied input sat at a limit in more than
//!   that fraction of the epoch's samples is executed as under-modelling;
//! - **runaway** (ours, `runaway_guard`): K_wait consecutive samples with
//!   the input at a limit while |w − y| grows → under at once;
//! - **a saturated epoch** (ours, `saturated_epoch`): past T_C, with
//!   at least NODT samples, the input at a limit in more than
//!   `over_saturation_limit` of the epoch's samples and of the last NODT
//!   → under at once, once until a block of NODT below it re-arms it;
//! - **least-squares look-ahead** (ours, `lookahead_ratio`): once per epoch
//!   the caller fits the recent samples by batch least squares
//!   ([`ModOrder::lookahead`]); V_n above the correct bound with
//!   V_{n_max} < ratio·V_n is under-modelling: at once to the first order
//!   that explains the window, at most +DUM, and no decrease below it later;
//! - **thresholds scaled to the setpoint** (ours, `reference_amplitude`):
//!   every J and J̇ threshold times (max|w| / A_ref)²
//!   ([`ModOrder::observe_setpoint`]);
//! - **over-parametrised** (ours, `cancellation_tolerance`): once per epoch
//!   at t ≥ T_C the caller checks the estimated B̂/Â for near pole–zero
//!   pairs ([`ModOrder::structure`]); any is over-modelling, −DOM at once.
//!
//! T_C, the change time to zero slope, is the first t at which J̇ ≤ J̇_Zm,
//! clamped into [T_Cmin, T_Cmax]. Under-modelling is tested before
//! over-modelling (it is the faster, more dangerous failure, 5.2). An
//! indication is accepted after K_wait consecutive samples; the order moves
//! by +DUM (under) or −DOM (over) within [n_min, n_max], t_order and J
//! restart, and evaluation waits NUDT (after an increase) or NODT (after a
//! decrease) samples for the estimator to converge.

use crate::error::{non_negative, positive, Error, Result};
use crate::stats::chi2_upper_quantile;
use serde::Serialize;

/// Largest [`ModConfig::refit_window`] accepted.
pub const MAX_REFIT_WINDOW: usize = 100_000;

/// The largest sample counter a snapshot may restore (2⁵³): a run at 1 µs
/// reaches it after 285 years, and increments from it cannot overflow.
pub const MAX_RESTORED_COUNT: usize = 1 << 53;

/// MOD parameters (thesis 6.1, step 1). `Default` is the `flexible-link`
/// preset.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModConfig {
    /// Whether MOD acts. Default true.
    pub enabled: bool,
    /// Smallest order MOD may choose. Default 2.
    pub n_min: usize,
    /// Largest order MOD may choose. Default 12.
    pub n_max: usize,
    /// T_Cmin \[s\].
    pub t_c_min: f64,
    /// T_Cmax \[s\].
    pub t_c_max: f64,
    /// T_U \[s\] (≤ T_Cmin).
    pub t_u: f64,
    /// K_wait: samples an indication must persist before it is accepted.
    pub k_wait: usize,
    /// NUDT: samples to wait after an increase (under-modelling change).
    pub nudt: usize,
    /// NODT: samples to wait after a decrease (over-modelling change).
    pub nodt: usize,
    /// J_Rm: maximum J for correct modelling, t ≤ T_C.
    pub j_rm: f64,
    /// J̇_Rm: maximum J̇ for correct modelling, t ≤ T_C.
    pub jdot_rm: f64,
    /// J_Zm: maximum J for correct modelling, t ≥ T_C.
    pub j_zm: f64,
    /// J̇_Zm: maximum J̇ (zero slope) for correct modelling, t ≥ T_C.
    pub jdot_zm: f64,
    /// J_Znl ≥ J_Zm: allowance for nonlinearities.
    pub j_znl: f64,
    /// J̇_Znl ≥ J̇_Zm: allowance for nonlinearities.
    pub jdot_znl: f64,
    /// J_RU: minimum J for under-modelling, t ≤ T_U.
    pub j_ru: f64,
    /// J̇_RU: minimum J̇ for under-modelling, t ≤ T_U.
    pub jdot_ru: f64,
    /// J_RO: minimum J for over-modelling, t ≤ T_C.
    pub j_ro: f64,
    /// J̇_RO: minimum J̇ for over-modelling, t ≤ T_C.
    pub jdot_ro: f64,
    /// J_ZO: minimum J for over-modelling, t ≥ T_C.
    pub j_zo: f64,
    /// J̇_ZO: minimum J̇ for over-modelling, t ≥ T_C.
    pub jdot_zo: f64,
    /// DUM: order added at an under-modelling change.
    pub dum: usize,
    /// DOM: order removed at an over-modelling change.
    pub dom: usize,
    /// Samples of recent data the new model is re-estimated over when a
    /// change is executed ([`Rls::refit`](crate::estimate::rls::Rls::refit)); 0 is the
    /// thesis's change: the estimator keeps the shared coefficients and
    /// their covariance, new ones start at zero. Not in the thesis (ours,
    /// `docs/mod.md`); default 100 samples in both presets.
    pub refit_window: usize,
    /// Over-parametrisation check (ours, `docs/mod.md`): once per epoch, when
    /// correct modelling is verified, the estimated B̂/Â is searched for
    /// pole–zero pairs closer than this in the z plane (a common factor the
    /// data cannot fix, thesis 5.3); any found is an over-modelling
    /// indication and the order drops by DOM. 0 switches it off. Default
    /// 1e-3 in both presets, below the 2-mode link's own 2.5e-3 pair.
    pub cancellation_tolerance: f64,
    /// Under-modelling after the change time (ours, `docs/mod.md`): at
    /// t ≥ T_C, J ≥ J_RU with J̇ > max(J̇_Zm, J̇_Znl) — the loop is stable
    /// but keeps accumulating an under-modelling level of error, without a
    /// zero slope — indicates under-modelling (tested before the zero-slope
    /// over-modelling guard). Default true in both presets.
    pub under_after_t_c: bool,
    /// Over-modelling needs a working loop (ours, `docs/mod.md`): an
    /// over-modelling indication accepted in an epoch in which the applied
    /// input sat at u_min or u_max in more than this fraction of the samples
    /// is executed as under-modelling (+DUM). Over-modelled loops "work
    /// well" (thesis 6.1.1); a loop that holds its actuator at a limit does
    /// not, and the error it makes is the under-modelled model's. The same
    /// fraction judges a saturated epoch ([`ModConfig::saturated_epoch`]).
    /// 1 switches both off. Default 0.5 in both presets.
    pub over_saturation_limit: f64,
    /// Standard deviation σ of the measurement noise on y (ours,
    /// `docs/mod.md`): every threshold stands on the noise floor a correct
    /// model leaves, f = σ²·(1 + Σ âᵢ²) per sample (output noise v seen
    /// through Â: the prediction error of the true ARX model is Â(q⁻¹)v).
    /// J̇ thresholds are raised by [`NOISE_SAMPLE_FACTOR`]·f/h and J
    /// thresholds by [`NOISE_SUM_FACTOR`]·Σf over the epoch. 0 (the
    /// default) is the noise-free loop the thesis simulates.
    pub noise_std: f64,
    /// Runaway guard (ours, `docs/mod.md`): K_wait consecutive samples with
    /// the applied input at a limit (either: a law that bangs between its
    /// limits is as helpless as one held at one) while |w − y| grows at
    /// each — the controller pushes with all it has and the output moves
    /// away from the setpoint — indicate under-modelling at once, whatever
    /// J says (a well-predicted runaway keeps J small). Default true in both
    /// presets.
    pub runaway_guard: bool,
    /// Least-squares look-ahead (ours, `docs/mod.md`): once per epoch, as
    /// soon as the recent-data buffer holds [`LOOKAHEAD_ROWS_PER_PARAMETER`]
    /// rows per parameter of order n_max, the current order n and n_max are
    /// fitted by least squares over the last `refit_window` samples
    /// ([`crate::estimate::least_squares`], [`ModOrder::lookahead`]): if V_n exceeds
    /// the correct-modelling bound max(J_Zm, J_Znl) (on the noise floor) and
    /// V_{n_max} < ratio·V_n, the data the loop has just produced say the
    /// model is too small, and the order goes at once to the first one that
    /// explains them, at most DUM up; no later decrease goes below it. It
    /// sees what J cannot: the samples of the post-change wait, in which
    /// the step transient that reveals a weak mode may already be over. 0
    /// switches it off. Needs `refit_window` ≥ 4·n_max. Default 1e-3 in both
    /// presets.
    pub lookahead_ratio: f64,
    /// The setpoint amplitude the J and J̇ thresholds are calibrated for
    /// (ours, `docs/mod.md`): on a linear plant J scales with the square of
    /// the setpoint, so every threshold is multiplied by (A/A_ref)², with A
    /// the largest |w| seen so far (at least [`MIN_AMPLITUDE_FRACTION`]·A_ref;
    /// until a non-zero w is seen, 1). The noise floor is not scaled (σ is
    /// absolute). 0 keeps the thesis's absolute thresholds. Default 1 rad
    /// (the thesis's unit step) for `flexible-link`; 0 for `hydraulic`,
    /// whose J does not scale so.
    pub reference_amplitude: f64,
    /// Largest dead time \[samples\] the on-line delay estimate may choose
    /// (ours, `docs/robustness.md`): once per epoch, with the look-ahead,
    /// the current order is fitted by least squares over the recent window
    /// for every delay from the estimator's own `delay` to `delay_max`; a
    /// delay whose loss is below `lookahead_ratio` × the current delay's
    /// becomes the controller's (bumpless, re-estimated over the window).
    /// 0 (the default): the delay stays as configured.
    pub delay_max: usize,
    /// On-line noise estimate (ours, `docs/mod.md`, default true): when
    /// `noise_std` is 0, MOD estimates the measurement noise from the data
    /// ([`ModOrder::set_noise_estimate`]) and stands its thresholds on that
    /// floor as on a told σ. false: the thesis's absolute thresholds
    /// (`mod.preset=thesis`).
    pub noise_estimate: bool,
    /// False-alarm rate α ∈ (0, 0.5) of the window over-modelling test: a
    /// correctly modelled window's loss difference V_k − V_n exceeds the
    /// noise's bound σ̂²·χ²_{1−α}(2(n − k)) with probability α (white
    /// residuals). Default 0.01.
    pub false_alarm: f64,
    /// Saturated-epoch rule (ours, `docs/mod.md`): past T_C, with at least
    /// NODT samples in the epoch, the input at u_min or u_max in more than
    /// `over_saturation_limit` of the epoch's samples and of the last NODT
    /// (judged at the end of each block of NODT samples) indicates
    /// under-modelling at once (+DUM), once until a block below the
    /// fraction re-arms it. Past T_C a correct model has converged,
    /// and a law that keeps banging its actuator between the limits is an
    /// under-modelled one's. Default true in both presets.
    pub saturated_epoch: bool,
    /// Output-error window test (ours, `docs/mod.md`): the window
    /// over-modelling test judges the orders on output-error losses
    /// ([`crate::estimate::output_error`]) when the window allows it (the
    /// reference order's output-error fit within the noise), and on the
    /// least-squares losses otherwise. Under measurement noise an ARX loss
    /// keeps falling past the plant's order (its equation error Â·e is
    /// coloured); an output-error loss does not. false: least-squares
    /// losses only. Default true in both presets.
    pub output_error: bool,
    /// Deferred refit (ours, `docs/mod.md`, "Executing a change"): before
    /// the first noise estimate (with `noise_estimate` on and no told
    /// level), an increase decided on fewer recent samples than two per
    /// parameter of the new order, or a decrease on fewer than one,
    /// leaves the estimator at its order and model until the window
    /// holds two per parameter (or all of `refit_window`, if shorter), and
    /// then refits it at the new order.
    /// false: refitted at once from the samples there are. Default true
    /// in both presets.
    pub defer_refit: bool,
    /// An extended B for a dead time the prior's check leaves open (ours,
    /// `docs/robustness.md`, "Dead time"): when the estimator's order
    /// change ends the prior's dead-time check before its test, with the
    /// configured dead time unmoved and a longer one predicting better so
    /// far, B̂ carries one extra coefficient (Clarke's extended B) until
    /// MOD's first look-ahead. false: the order change ends the check
    /// alone. Default true in both presets.
    pub open_delay_extension: bool,
}

/// Rows per parameter the output-error window test asks of its reference
/// order: m = min(n, ⌊rows / (3 · this)⌋), three parameters per order (a,
/// b and one initial output).
pub const OUTPUT_ERROR_ROWS_PER_PARAMETER: usize = 3;

/// The largest factor the thresholds are scaled by.
pub const MAX_THRESHOLD_SCALE: f64 = 1e100;

/// The smallest setpoint amplitude, as a fraction of
/// [`ModConfig::reference_amplitude`], that the thresholds are scaled to (a
/// tiny step does not get thresholds of zero).
pub const MIN_AMPLITUDE_FRACTION: f64 = 0.01;

/// The noise estimate is refreshed every this many refit windows (10 s on
/// the presets' link, 5 s on the arm): one least-squares fit of order n_max
/// per period, 40 µs every 1000 samples at n_max = 12, about 5 % of an
/// adaptive step at order 6 (`cargo bench --bench adaptive -- noise_estimate`).
/// The first estimate ([`NOISE_ESTIMATE_DOF`]) is the one that matters:
/// refreshing every window instead changes no condition of the robustness
/// matrix by more than one run.
pub const NOISE_ESTIMATE_WINDOWS: usize = 10;

/// Residual degrees of freedom ν = rows − 2·n_max the order-n_max fit must
/// leave before MOD takes its first noise estimate: σ̂² = V/ν then has a
/// relative standard deviation of √(2/ν) = 0.35 (σ̂ within about ±18 %),
/// whatever n_max. On the link's presets (n_max = 12) it arrives after 52
/// samples, before the epoch that follows a first change at the start
/// opens (NODT = 50 samples after it), so that epoch's decisions stand on
/// the noise; ν = 2·n_max = 24 (two rows per parameter) comes 8 samples
/// after it. docs/mod.md ("Not told, MOD estimates σ") gives the
/// robustness matrix for ν from 8 to 20 and for ν = 2·n_max.
pub const NOISE_ESTIMATE_DOF: usize = 16;

/// Rows the look-ahead's least-squares window must hold per parameter of
/// the largest model (2·n_max parameters) before it is judged.
pub const LOOKAHEAD_ROWS_PER_PARAMETER: usize = 2;

/// How many times the noise's χ² bound the look-ahead window's V_{n−k} − V_n
/// must exceed for the over-parametrisation check to leave a near-cancelled
/// pair alone as the plant's own ([`ModOrder::structure`]). Under output
/// noise the ARX equation error A(q⁻¹)v is coloured and one more order
/// fits part of it: across the robustness matrix those differences reach
/// 108 times the bound; a pair the plant has (the 3-mode link's, 3.9e-5
/// apart) exceeds it 10¹⁶-fold on a noise-free window.
pub const PAIR_EVIDENCE: f64 = 1e3;

/// The most orders below the current one the look-ahead's window keeps
/// losses for ([`ModOrder::structure`]).
pub const EVIDENCE_ORDERS: usize = 4;

/// The losses of the epoch's look-ahead window at the current order and up
/// to [`EVIDENCE_ORDERS`] orders below it: the over-parametrisation check
/// judges its finding on them ([`ModOrder::structure`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct WindowEvidence {
    order: usize,
    current: f64,
    /// V_{order − 1 − i}, the first `count`.
    below: [f64; EVIDENCE_ORDERS],
    count: usize,
}

/// What the loop's input and tracking did at one sample, for the rules that
/// look beyond the prediction error.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LoopSample {
    /// The applied u is at u_min or u_max ([`ModConfig::over_saturation_limit`]).
    pub input_saturated: bool,
    /// The applied u is at a limit, as it was at the previous sample (at
    /// either limit), and |w − y| grew since ([`ModConfig::runaway_guard`]).
    pub running_away: bool,
}

/// A single sample's e² exceeds this many times its variance with
/// probability 0.27 % for Gaussian noise (3σ).
pub const NOISE_SAMPLE_FACTOR: f64 = 9.0;
/// An epoch's J exceeds this many times its noise-only mean with small
/// probability once it holds a few tens of samples (the sum of n e² has
/// mean n·f and standard deviation √(2n)·f).
pub const NOISE_SUM_FACTOR: f64 = 2.0;

impl Default for ModConfig {
    fn default() -> Self {
        ModConfig::flexible_link()
    }
}

impl ModConfig {
    /// Thesis 6.1.1 (flexible link). K_wait, NUDT, NODT are not printed:
    /// 3, 50 and 50 samples (0.03 s, 0.5 s, 0.5 s at h = 0.01 s) here; the
    /// refit window (ours) is 100 samples (1 s).
    pub fn flexible_link() -> Self {
        ModConfig {
            enabled: true,
            n_min: 2,
            n_max: 12,
            t_c_min: 1.4,
            t_c_max: 2.5,
            t_u: 0.5,
            k_wait: 3,
            nudt: 50,
            nodt: 50,
            j_rm: 5e-9,
            jdot_rm: 5e-9,
            j_zm: 1e-9,
            jdot_zm: 1e-12,
            j_znl: 1e-9,
            jdot_znl: 1e-12,
            j_ru: 1e-4,
            jdot_ru: 1e-3,
            j_ro: 1e-6,
            jdot_ro: 1e-5,
            j_zo: 1e-8,
            jdot_zo: 1e-8,
            dum: 2,
            dom: 1,
            refit_window: 100,
            cancellation_tolerance: 1e-3,
            under_after_t_c: true,
            over_saturation_limit: 0.5,
            noise_std: 0.0,
            runaway_guard: true,
            lookahead_ratio: 1e-3,
            reference_amplitude: 1.0,
            delay_max: 0,
            noise_estimate: true,
            false_alarm: 0.01,
            saturated_epoch: true,
            output_error: true,
            defer_refit: true,
            open_delay_extension: true,
        }
    }

    /// Thesis 6.1.2 (hydraulic arm). K_wait, NUDT, NODT are not printed:
    /// 20, 100 and 100 samples (0.1 s, 0.5 s, 0.5 s at h = 5 ms) here; the
    /// refit window (ours) is 100 samples (0.5 s).
    pub fn hydraulic() -> Self {
        ModConfig {
            enabled: true,
            n_min: 1,
            n_max: 8,
            t_c_min: 2.0,
            t_c_max: 3.5,
            t_u: 1.0,
            k_wait: 20,
            nudt: 100,
            nodt: 100,
            j_rm: 5e-9,
            jdot_rm: 5e-9,
            j_zm: 5e-9,
            jdot_zm: 1e-14,
            j_znl: 1e-8,
            jdot_znl: 1e-8,
            j_ru: 1e-2,
            jdot_ru: 1e-2,
            j_ro: 1e-8,
            jdot_ro: 1e-4,
            j_zo: 1.0,
            jdot_zo: 1.0,
            dum: 1,
            dom: 1,
            // The arm is not linear (orifice flow, the spool limit): its J
            // does not scale with the square of the setpoint, and scaling
            // the thresholds to it did not help (docs/mod.md).
            reference_amplitude: 0.0,
            // Our other additions (refit, the over-parametrisation check,
            // under after T_C, the input-limit rules, the noise floor, the
            // look-ahead) are the same in both presets.
            ..Self::flexible_link()
        }
    }

    /// The step of a change of `kind`: DUM for under-modelling, DOM otherwise.
    fn step(&self, kind: Modelling) -> usize {
        if kind == Modelling::Under {
            self.dum
        } else {
            self.dom
        }
    }

    /// The preset for a loop sampled at `h`: the hydraulic one at the
    /// arm's 5 ms period (below 8 ms), else the flexible link's.
    pub fn preset_for_period(h: f64) -> Self {
        if h < 0.008 {
            Self::hydraulic()
        } else {
            Self::flexible_link()
        }
    }

    /// The preset called `name` (`flexible-link` or `hydraulic`).
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "flexible-link" => Ok(Self::flexible_link()),
            "hydraulic" => Ok(Self::hydraulic()),
            _ => Err(Error::invalid(
                "mod.preset",
                name,
                "expected flexible-link or hydraulic",
            )),
        }
    }

    /// Checks every parameter, naming the offending one.
    pub fn validate(&self) -> Result<()> {
        if self.n_min == 0 || self.n_min > self.n_max {
            return Err(Error::invalid(
                "mod.n_min",
                self.n_min,
                format!("must be 1..=mod.n_max = {}", self.n_max),
            ));
        }
        if self.n_max > crate::estimate::rls::MAX_ORDER {
            return Err(Error::invalid(
                "mod.n_max",
                self.n_max,
                format!("must be ≤ {}", crate::estimate::rls::MAX_ORDER),
            ));
        }
        if !(self.false_alarm > 0.0 && self.false_alarm < 0.5) {
            return Err(Error::invalid(
                "mod.false_alarm",
                self.false_alarm,
                "must be in (0, 0.5)",
            ));
        }
        positive("mod.t_c_min", self.t_c_min)?;
        if !(self.t_c_max >= self.t_c_min) {
            return Err(Error::invalid(
                "mod.t_c_max",
                self.t_c_max,
                format!("must be ≥ mod.t_c_min = {}", self.t_c_min),
            ));
        }
        non_negative("mod.t_u", self.t_u)?;
        if self.t_u > self.t_c_min {
            return Err(Error::invalid(
                "mod.t_u",
                self.t_u,
                format!("must be ≤ mod.t_c_min = {} (thesis 6.1)", self.t_c_min),
            ));
        }
        for (name, v) in [
            ("mod.j_rm", self.j_rm),
            ("mod.jdot_rm", self.jdot_rm),
            ("mod.j_zm", self.j_zm),
            ("mod.jdot_zm", self.jdot_zm),
            ("mod.j_znl", self.j_znl),
            ("mod.jdot_znl", self.jdot_znl),
            ("mod.j_ru", self.j_ru),
            ("mod.jdot_ru", self.jdot_ru),
            ("mod.j_ro", self.j_ro),
            ("mod.jdot_ro", self.jdot_ro),
            ("mod.j_zo", self.j_zo),
            ("mod.jdot_zo", self.jdot_zo),
            ("mod.cancellation_tolerance", self.cancellation_tolerance),
            ("mod.noise_std", self.noise_std),
            ("mod.reference_amplitude", self.reference_amplitude),
        ] {
            non_negative(name, v)?;
        }
        if self.j_znl < self.j_zm {
            return Err(Error::invalid(
                "mod.j_znl",
                self.j_znl,
                "must be ≥ mod.j_zm",
            ));
        }
        if self.jdot_znl < self.jdot_zm {
            return Err(Error::invalid(
                "mod.jdot_znl",
                self.jdot_znl,
                "must be ≥ mod.jdot_zm",
            ));
        }
        let most = crate::estimate::rls::MAX_ORDER;
        for (name, step) in [("mod.dum", self.dum), ("mod.dom", self.dom)] {
            if !(1..=most).contains(&step) {
                return Err(Error::invalid(name, step, format!("must be 1..={most}")));
            }
        }
        if !(0.0..=1.0).contains(&self.lookahead_ratio) {
            return Err(Error::invalid(
                "mod.lookahead_ratio",
                self.lookahead_ratio,
                "must be a fraction in [0, 1] (0 = off)",
            ));
        }
        if !(0.0..=1.0).contains(&self.over_saturation_limit) {
            return Err(Error::invalid(
                "mod.over_saturation_limit",
                self.over_saturation_limit,
                "must be a fraction in [0, 1] (1 = off)",
            ));
        }
        if self.delay_max > crate::control::adaptive::MAX_DELAY {
            return Err(Error::invalid(
                "mod.delay_max",
                self.delay_max,
                format!("must be ≤ {}", crate::control::adaptive::MAX_DELAY),
            ));
        }
        if self.refit_window > MAX_REFIT_WINDOW {
            return Err(Error::invalid(
                "mod.refit_window",
                self.refit_window,
                format!("must be ≤ {MAX_REFIT_WINDOW} samples"),
            ));
        }
        Ok(())
    }
}

/// What the cost function indicates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Modelling {
    /// Nothing decided yet, or correct.
    Undecided,
    /// Under-modelling: the order should grow.
    Under,
    /// Over-modelling: the order should shrink.
    Over,
    /// Verified correct at t ≥ T_C.
    Correct,
}

/// The MOD state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "state", rename_all = "lowercase")]
pub enum ModState {
    /// Waiting for the estimator to converge after a change.
    Settling {
        /// Samples left.
        remaining: usize,
    },
    /// Evaluating the guards.
    Watching,
    /// An indication seen for `count` consecutive samples.
    Pending {
        /// Under or over.
        kind: Modelling,
        /// Consecutive samples so far.
        count: usize,
    },
    /// Correct modelling verified; still watching for a new mismatch.
    Converged,
}

/// An executed order change.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OrderChange {
    /// Time of the change \[s\].
    pub t: f64,
    /// Order before.
    pub from: usize,
    /// Order after.
    pub to: usize,
    /// The guard that fired, with the values that fired it.
    pub reason: String,
}

/// The MOD state machine.
#[derive(Debug, Clone)]
pub struct ModOrder {
    cfg: ModConfig,
    h: f64,
    state: ModState,
    order: usize,
    /// Samples in the current epoch (t_order = steps·h).
    steps: usize,
    /// Samples of the current epoch with the input at a limit.
    saturated_steps: usize,
    /// Consecutive samples (outside Settling) of a runaway.
    runaway_steps: usize,
    /// 1 + Σ âᵢ² of the current estimate (the caller's; 1 until set).
    noise_gain: f64,
    /// The noise floor of this sample's e², σ²·noise_gain.
    noise_floor: f64,
    /// Σ of the noise floor over the current epoch.
    noise_j: f64,
    /// J and J̇ of the current epoch.
    cost: crate::control::cost::EstimatorCost,
    /// T_C of the current epoch, once detected.
    t_c: Option<f64>,
    modelling: Modelling,
    /// Whether this epoch's estimated model has been checked for common factors.
    structure_checked: bool,
    /// Whether this epoch's data have been judged by the least-squares look-ahead.
    lookahead_checked: bool,
    /// The epoch's look-ahead window, for the over-parametrisation check
    /// ([`WindowEvidence`]).
    window_evidence: Option<WindowEvidence>,
    /// Samples of the epoch before its look-ahead may run (NODT in a
    /// re-opened epoch, else 0).
    lookahead_after: usize,
    /// Samples until the look-ahead that a hand-over from probing asked
    /// for is due (counted through a wait after an order change too).
    handover_lookahead: Option<usize>,
    /// The epoch was re-opened by a converged loop's rise of J
    /// ([`ModOrder::reopen`]); its J rules' over indications are not acted on.
    reopened: bool,
    /// The smallest order the look-ahead has shown necessary (0: none yet).
    proven_order: usize,
    /// The largest |w| seen so far ([`ModConfig::reference_amplitude`]).
    setpoint_peak: f64,
    /// The thresholds' scale for that peak ([`ModOrder::threshold_scale`]).
    scale: f64,
    /// The on-line estimate σ̂ of the measurement noise (0 until the first;
    /// [`ModOrder::set_noise_estimate`]).
    noise_estimate: f64,
    /// [`ModOrder::noise_std`], kept with the told level and the estimate
    /// it is chosen from (read several times a sample).
    noise_level: f64,
    /// Samples since the last noise estimate.
    since_noise_estimate: usize,
    /// The highest order a runaway-guard or saturated-epoch increase went to
    /// (0: none); the window over-modelling test does not go below it.
    runaway_order: usize,
    /// A saturated epoch raised the order, and no block of NODT samples past
    /// T_C has since had the input at its limits in at most
    /// `over_saturation_limit` of them (or the epoch so).
    saturation_raised: bool,
    /// The epoch's step count and saturated-sample count at the start of
    /// the current block of NODT samples (the saturated-epoch rule judges
    /// the block just ended).
    block_start: (usize, usize),
}

impl ModOrder {
    /// MOD for a loop sampled at `h` whose estimator starts at `order`.
    pub fn new(cfg: ModConfig, h: f64, order: usize) -> Result<Self> {
        cfg.validate()?;
        positive("h", h)?;
        if order < cfg.n_min || order > cfg.n_max {
            return Err(Error::invalid(
                "estimator.order",
                order,
                format!(
                    "N₀ must lie in [mod.n_min, mod.n_max] = [{}, {}]",
                    cfg.n_min, cfg.n_max
                ),
            ));
        }
        Ok(ModOrder {
            cfg,
            h,
            state: ModState::Watching,
            order,
            steps: 0,
            saturated_steps: 0,
            runaway_steps: 0,
            noise_gain: 1.0,
            noise_floor: 0.0,
            noise_j: 0.0,
            cost: Default::default(),
            t_c: None,
            modelling: Modelling::Undecided,
            structure_checked: false,
            lookahead_checked: false,
            window_evidence: None,
            lookahead_after: 0,
            handover_lookahead: None,
            reopened: false,
            proven_order: 0,
            setpoint_peak: 0.0,
            scale: 1.0,
            noise_estimate: 0.0,
            noise_level: cfg.noise_std,
            since_noise_estimate: usize::MAX / 2,
            runaway_order: 0,
            saturation_raised: false,
            block_start: (0, 0),
        })
    }

    /// Current state.
    pub fn state(&self) -> ModState {
        self.state
    }

    /// The order MOD currently wants.
    pub fn order(&self) -> usize {
        self.order
    }

    /// What the last evaluation indicated.
    pub fn modelling(&self) -> Modelling {
        self.modelling
    }

    /// t_order \[s\].
    pub fn t_order(&self) -> f64 {
        self.steps as f64 * self.h
    }

    /// The configuration.
    pub fn config(&self) -> &ModConfig {
        &self.cfg
    }

    /// Changes parameters between samples (thresholds, steps, bounds).
    pub fn set_config(&mut self, cfg: ModConfig) -> Result<()> {
        cfg.validate()?;
        self.cfg = cfg;
        self.scale = self.compute_scale();
        self.noise_level = self.chosen_noise_level();
        Ok(())
    }

    /// J and J̇ of the current epoch.
    pub fn cost(&self) -> crate::control::cost::EstimatorCost {
        self.cost
    }

    /// One sample with the estimator's prediction error y − ŷ; `t` is the
    /// absolute time (for the log). Returns the order change to execute, if
    /// any; the caller resizes the estimator. For a loop whose input can
    /// saturate use [`step_with_input`](Self::step_with_input).
    pub fn step(&mut self, t: f64, error: f64) -> Option<OrderChange> {
        self.step_with_input(t, error, LoopSample::default())
    }

    /// [`step`](Self::step) for a loop whose applied input may sit at a
    /// limit: `input` says whether it does and whether the loop runs away.
    pub fn step_with_input(
        &mut self,
        t: f64,
        error: f64,
        input: LoopSample,
    ) -> Option<OrderChange> {
        // A non-finite error would hold J at NaN for the rest of the epoch;
        // the sample is left out (the estimator refuses it too).
        if !(self.cfg.enabled && error.is_finite() && t.is_finite()) {
            return None;
        }
        if let Some(wait) = self.handover_lookahead.as_mut() {
            *wait = wait.saturating_sub(1);
        }
        if let ModState::Settling { remaining } = self.state {
            if remaining > 1 {
                self.state = ModState::Settling {
                    remaining: remaining - 1,
                };
            } else {
                self.new_epoch();
                self.state = ModState::Watching;
            }
            return None;
        }
        self.cost.push(error, self.h);
        self.steps = self.steps.saturating_add(1);
        self.saturated_steps = self
            .saturated_steps
            .saturating_add(input.input_saturated as usize);
        self.since_noise_estimate = self.since_noise_estimate.saturating_add(1);
        let sigma = self.noise_std();
        self.noise_floor = sigma * sigma * self.noise_gain;
        self.noise_j += self.noise_floor;
        let (j, j_dot) = (self.cost.j, self.cost.j_dot);
        self.runaway_steps = if input.running_away {
            self.runaway_steps + 1
        } else {
            0
        };
        let runaway = self.cfg.runaway_guard && self.runaway_steps >= self.cfg.k_wait.max(1);
        let saturated = !runaway && self.saturated_epoch();
        if runaway || saturated {
            self.modelling = Modelling::Under;
            let guard = if runaway {
                format!(
                    "under (runaway): the input at its limits for {} samples while |w − y| grew",
                    self.runaway_steps
                )
            } else {
                format!(
                    "under (saturated epoch): past T_C the input at its limits in more than {:.0} % of the last NODT = {} samples and in {:.0} % of the epoch's {}",
                    100.0 * self.cfg.over_saturation_limit,
                    self.cfg.nodt,
                    100.0 * self.saturation_fraction(),
                    self.steps
                )
            };
            // At n_max nothing is executed: the count starts again and the
            // state stays as it was.
            self.runaway_steps = 0;
            let before = self.state;
            let change = self.change(t, Modelling::Under, &guard, j, j_dot, self.cfg.dum);
            match &change {
                // A runaway shows the order it left too small, however a
                // later quiet window fits it.
                Some(c) => {
                    self.runaway_order = self.runaway_order.max(c.to);
                    self.saturation_raised |= saturated;
                }
                None => self.state = before,
            }
            return change;
        }
        self.evaluate(t, j, j_dot)
    }

    /// The measurement-noise level MOD's thresholds stand on: the told
    /// [`ModConfig::noise_std`] if it is > 0, else the on-line estimate σ̂.
    pub fn noise_std(&self) -> f64 {
        self.noise_level
    }

    fn chosen_noise_level(&self) -> f64 {
        if self.cfg.noise_std > 0.0 {
            self.cfg.noise_std
        } else {
            self.noise_estimate
        }
    }

    /// The rows the noise estimate should be fitted over now, given that the
    /// caller holds `buffered` recent samples, if one is due: every
    /// [`NOISE_ESTIMATE_WINDOWS`] × `refit_window` samples, the first as soon
    /// as the newest min(`refit_window`, `buffered` − n_max) rows leave an
    /// order-n_max fit [`NOISE_ESTIMATE_DOF`] residual degrees of freedom.
    /// The caller fits order n_max by least squares over the newest rows and
    /// reports with [`set_noise_estimate`](Self::set_noise_estimate).
    pub fn noise_estimate_due(&self, buffered: usize) -> Option<usize> {
        let c = &self.cfg;
        if self.since_noise_estimate < NOISE_ESTIMATE_WINDOWS * c.refit_window {
            return None;
        }
        let rows = self.newest_rows(buffered);
        (c.enabled
            && c.noise_estimate
            && c.noise_std == 0.0
            && rows >= 2 * c.n_max + NOISE_ESTIMATE_DOF)
            .then_some(rows)
    }

    /// The newest rows a least-squares fit over the recent window uses,
    /// min(`refit_window`, `buffered` − n_max), if the window is full
    /// enough: a refit buffer and [`LOOKAHEAD_ROWS_PER_PARAMETER`] rows per
    /// parameter of order n_max (every fit up to n_max then has its rows
    /// complete).
    fn window_rows(&self, buffered: usize) -> Option<usize> {
        let c = &self.cfg;
        let rows = self.newest_rows(buffered);
        (c.refit_window > 0 && rows >= LOOKAHEAD_ROWS_PER_PARAMETER * 2 * c.n_max).then_some(rows)
    }

    /// Rows of the recent window whose order-n_max regressor is complete,
    /// given `buffered` samples: min(`refit_window`, `buffered` − n_max).
    fn newest_rows(&self, buffered: usize) -> usize {
        self.cfg
            .refit_window
            .min(buffered.saturating_sub(self.cfg.n_max))
    }

    /// The on-line noise estimate from the least-squares loss `v_max` of
    /// order n_max over `rows` recent samples: σ̂² = V / (rows − 2·n_max),
    /// the residual variance of the largest model MOD may use (an
    /// over-parametrised model leaves the noise and fits all else).
    pub fn set_noise_estimate(&mut self, v_max: f64, rows: usize) {
        self.since_noise_estimate = 0;
        let dof = rows.saturating_sub(2 * self.cfg.n_max).max(1) as f64;
        let s2 = v_max / dof;
        if s2.is_finite() && s2 >= 0.0 {
            self.noise_estimate = s2.sqrt();
            self.noise_level = self.chosen_noise_level();
        }
    }

    /// Fraction of the current epoch's samples with the input at a limit.
    pub fn saturation_fraction(&self) -> f64 {
        if self.steps == 0 {
            0.0
        } else {
            self.saturated_steps as f64 / self.steps as f64
        }
    }

    /// The saturated-epoch rule, judged at the end of each block of NODT
    /// samples once the epoch is past T_C: the input at its limits in more
    /// than `over_saturation_limit` of the epoch's samples *and* of the
    /// block's says the model is too small for the loop to work. Past T_C a
    /// correct model has converged, and a GPC that keeps banging its
    /// actuator between the limits (an under-modelled arm's limit cycle, a
    /// too-small model under noise) gains nothing from waiting; the block's
    /// fraction keeps a long slew that has ended (the epoch's fraction
    /// still above the limit, the input free for the last NODT samples)
    /// from reading as one. A slew still under way past T_C (servo-from-3's
    /// 5 rad at amplitude 5) reads as one: a loop whose steps keep the
    /// actuator at its limits beyond T_C is indistinguishable here from a
    /// limit cycle. It fires once and re-arms at a block below the
    /// fraction, so that a loop that bangs at any order (its input's noise,
    /// not its model) is raised by DUM once and not to n_max.
    fn saturated_epoch(&mut self) -> bool {
        let c = &self.cfg;
        let block = c.nodt.max(1);
        if self.steps - self.block_start.0 < block {
            return false;
        }
        let (start, saturated_at_start) =
            std::mem::replace(&mut self.block_start, (self.steps, self.saturated_steps));
        let judged = c.saturated_epoch
            && c.over_saturation_limit < 1.0
            && self.t_c.is_some_and(|t_c| self.t_order() >= t_c);
        if !judged {
            return false;
        }
        let limit = c.over_saturation_limit;
        let in_block = (self.saturated_steps - saturated_at_start) as f64;
        let saturated = in_block > limit * (self.steps - start) as f64
            && self.saturated_steps as f64 > limit * self.steps as f64;
        if !saturated {
            self.saturation_raised = false;
        }
        saturated && !self.saturation_raised
    }

    /// Tells MOD the current estimate's Â(q⁻¹) = 1 + a₁q⁻¹ + … (its
    /// coefficients a₁…), from which the noise floor of
    /// [`ModConfig::noise_std`] is computed; call before each
    /// [`step_with_input`](Self::step_with_input). Without it the floor is σ².
    pub fn set_estimated_a(&mut self, a: &[f64]) {
        self.noise_gain = crate::estimate::rls::output_noise_gain(a);
    }

    /// Records the setpoint w(t) for the amplitude scaling of the thresholds
    /// ([`ModConfig::reference_amplitude`]); call before each
    /// [`step_with_input`](Self::step_with_input).
    pub fn observe_setpoint(&mut self, w: f64) {
        if w.is_finite() && w.abs() > self.setpoint_peak {
            self.setpoint_peak = w.abs();
            self.scale = self.compute_scale();
        }
    }

    /// The factor (A/A_ref)² every J and J̇ threshold is multiplied by: 1
    /// without a reference amplitude, or until a non-zero setpoint has been
    /// observed (a caller that never reports w gets the thesis's absolute
    /// thresholds).
    pub fn threshold_scale(&self) -> f64 {
        self.scale
    }

    /// The factor a refit at an order change multiplies P₀ by,
    /// 1/[`threshold_scale`](Self::threshold_scale): the window's
    /// information grows with the setpoint amplitude squared, as the
    /// thresholds do, so that P₀ weighs against the data as it does at the
    /// reference amplitude (1 there).
    pub fn refit_p0_factor(&self) -> f64 {
        1.0 / self.threshold_scale()
    }

    /// [`threshold_scale`](Self::threshold_scale) from the configuration and
    /// the peak (kept in a field: the thresholds ask for it many times a sample).
    fn compute_scale(&self) -> f64 {
        let a_ref = self.cfg.reference_amplitude;
        if a_ref > 0.0 && self.setpoint_peak > 0.0 {
            // Saturated: an absurd ratio must not make the thresholds infinite.
            (self.setpoint_peak.max(MIN_AMPLITUDE_FRACTION * a_ref) / a_ref)
                .powi(2)
                .min(MAX_THRESHOLD_SCALE)
        } else {
            1.0
        }
    }

    /// A J threshold scaled to the setpoint and raised by the epoch's noise floor.
    fn j_threshold(&self, base: f64) -> f64 {
        base * self.threshold_scale() + NOISE_SUM_FACTOR * self.noise_j
    }

    /// A J̇ threshold scaled to the setpoint and raised by this sample's noise floor.
    fn jdot_threshold(&self, base: f64) -> f64 {
        base * self.threshold_scale() + NOISE_SAMPLE_FACTOR * self.noise_floor / self.h
    }

    /// The loop has handed over from probing to control: the look-ahead
    /// (and with it the window over-modelling test) is due once the window
    /// holds NODT samples of the controlled loop, in place of the epoch's
    /// own. A look-ahead made while the loop probed judged the probing
    /// signal, whose amplitude does not follow the setpoint's as the
    /// thresholds do (at a setpoint of 5 its window falls below the scaled
    /// bound and the 2-mode link stays at order 4); the controlled
    /// response to the setpoint is what the thresholds are scaled to. It
    /// is due in a wait after an order change too: its window fits do not
    /// depend on the estimator, whose settling the wait is for, and the
    /// controlled transient would leave the window before a long wait ends
    /// (fig6.8-A's NUDT = 2 s). The epoch (its cost, T_C and the J rules'
    /// state) goes on.
    pub fn hand_over(&mut self) {
        self.lookahead_checked = true;
        self.handover_lookahead = Some(self.cfg.nodt);
    }

    /// Starts the epoch over (its cost, T_C and checks), e.g. after the
    /// controller changed its dead time: the epoch's errors were those of
    /// the old one.
    pub fn restart_epoch(&mut self) {
        if !matches!(self.state, ModState::Settling { .. }) {
            self.new_epoch();
            self.state = ModState::Watching;
        }
    }

    fn new_epoch(&mut self) {
        self.steps = 0;
        self.saturated_steps = 0;
        self.block_start = (0, 0);
        self.runaway_steps = 0;
        self.noise_j = 0.0;
        self.cost.reset();
        self.t_c = None;
        self.structure_checked = false;
        self.lookahead_checked = false;
        self.window_evidence = None;
        self.lookahead_after = 0;
    }

    /// A converged loop's zero-slope over indication, with the noise
    /// estimate on: once correct modelling has been verified, a J that rises
    /// again says the plant (or its operating point) changed, not that the
    /// model grew too large — the thesis's −DOM there drops a mode the
    /// plant may just have gained (mode-appears-at-5s at amplitude 0.1 goes
    /// 4 → 3 and diverges). The epoch starts over (J, t_order, T_C); in it
    /// the J rules' over indications are not acted on, under-modelling is
    /// (J rules, runaway guard), and the look-ahead, with the window
    /// over-modelling test, judges the window once it holds NODT samples
    /// of the new behaviour.
    fn reopen(&mut self) {
        self.new_epoch();
        self.state = ModState::Watching;
        self.modelling = Modelling::Undecided;
        self.reopened = true;
        self.lookahead_after = self.cfg.nodt;
    }

    /// The rows the look-ahead should be fitted over now, given that the
    /// caller holds `buffered` recent samples, if it is due: once per
    /// epoch, outside Settling (or NODT samples after a hand-over from
    /// probing, Settling or not: [`hand_over`](Self::hand_over)), with
    /// [`ModConfig::lookahead_ratio`] > 0, a
    /// refit buffer, the order below n_max (or above the window
    /// over-modelling test's floor, with the noise estimate on), and enough
    /// data — the newest
    /// min(`refit_window`, `buffered` − n_max) rows, at least
    /// [`LOOKAHEAD_ROWS_PER_PARAMETER`] per parameter of order n_max (every
    /// fit the look-ahead asks for, up to n_max, has those rows complete).
    /// The caller then runs [`lookahead`](Self::lookahead) with them.
    pub fn lookahead_due(&self, buffered: usize) -> Option<usize> {
        self.lookahead_window(buffered)
            .filter(|_| self.lookahead_applies())
    }

    /// The rows of the epoch's look-ahead window when its time has come
    /// (once per epoch, outside Settling, or NODT samples after a hand-over)
    /// and the buffer holds them, whether or not the look-ahead's tests
    /// apply ([`lookahead_applies`](Self::lookahead_applies)): an extended B
    /// ends there either way.
    pub fn lookahead_window(&self, buffered: usize) -> Option<usize> {
        // The cheap tests first: every sample pays for them.
        (self.lookahead_time() && self.cfg.enabled)
            .then(|| self.window_rows(buffered))
            .flatten()
    }

    /// Whether the look-ahead has a test to run: a ratio above 0, and the
    /// order below n_max or the window over-modelling test active.
    pub fn lookahead_applies(&self) -> bool {
        self.cfg.lookahead_ratio > 0.0
            && (self.order < self.cfg.n_max || self.window_over_applies())
    }

    /// The epoch's look-ahead time: once per epoch outside Settling, or
    /// NODT samples after a hand-over from probing.
    fn lookahead_time(&self) -> bool {
        let epoch_due = !self.lookahead_checked
            && self.steps >= self.lookahead_after
            && !matches!(self.state, ModState::Settling { .. });
        epoch_due || self.handover_lookahead == Some(0)
    }

    /// The least-squares look-ahead [`lookahead_due`](Self::lookahead_due)
    /// asked for. `loss(k)` is the least loss V_k of an order-k model over
    /// the same `samples` recent rows (the caller's data; V_k does not grow
    /// with k). With n the current order and the bound
    /// V_ok = max(J_Zm, J_Znl)·[`threshold_scale`](Self::threshold_scale)
    /// + [`NOISE_SUM_FACTOR`]·samples·f:
    ///
    /// - under-modelling when V_n > V_ok and V_{n_max} < ratio·V_n: the
    ///   largest model MOD may use explains the window `1/ratio` times
    ///   better than the current one;
    /// - the order needed is the smallest k > n with V_k ≤
    ///   max(min(V_ok, ratio·V_n), V_{n_max}/ratio); the change goes to min(k, n + DUM) at once (a
    ///   finding on a window of data, not a run of samples: there is no
    ///   K_wait to run; the thesis's DUM stays the largest step);
    /// - that order is *proven*: no later decrease goes below it (it acts
    ///   as a raised n_min; a quiet window fits a too-small model as well as
    ///   the right one, so a later over indication cannot undo what an
    ///   informative window showed).
    ///
    /// When it finds no under-modelling (or n = n_max), the window
    /// over-modelling test runs on the same data, with the noise estimate
    /// on ([`ModConfig::noise_estimate`]; `window_over` below).
    ///
    /// An error of `loss` is passed on; MOD's state then stays as it was
    /// apart from the epoch's check being spent. Each order is fitted once
    /// per window, whichever rule asks for it.
    pub fn lookahead(
        &mut self,
        t: f64,
        samples: usize,
        loss: &mut dyn FnMut(usize) -> Result<f64>,
        output_error_loss: &mut dyn FnMut(usize) -> Result<f64>,
    ) -> Result<Option<OrderChange>> {
        let mut fitted = [f64::NAN; crate::estimate::rls::MAX_ORDER + 1];
        let mut once = |k: usize| -> Result<f64> {
            if fitted[k].is_nan() {
                fitted[k] = loss(k)?;
            }
            Ok(fitted[k])
        };
        let mut fitted_oe = [f64::NAN; crate::estimate::rls::MAX_ORDER + 1];
        let mut once_oe = |k: usize| -> Result<f64> {
            if fitted_oe[k].is_nan() {
                fitted_oe[k] = output_error_loss(k)?;
            }
            Ok(fitted_oe[k])
        };
        self.judge_window(t, samples, &mut once, &mut once_oe)
    }

    /// [`lookahead`](Self::lookahead) on its memoised losses.
    fn judge_window(
        &mut self,
        t: f64,
        samples: usize,
        loss: &mut dyn FnMut(usize) -> Result<f64>,
        output_error_loss: &mut dyn FnMut(usize) -> Result<f64>,
    ) -> Result<Option<OrderChange>> {
        self.lookahead_checked = true;
        self.handover_lookahead = None;
        let c = self.cfg;
        let n = self.order;
        let v_n = loss(n)?;
        if c.noise_estimate && c.cancellation_tolerance > 0.0 && self.noise_std() > 0.0 {
            let count = c.dom.min(n - c.n_min).min(EVIDENCE_ORDERS);
            let mut below = [0.0; EVIDENCE_ORDERS];
            for (i, v) in below.iter_mut().take(count).enumerate() {
                *v = loss(n - 1 - i)?;
            }
            self.window_evidence = Some(WindowEvidence {
                order: n,
                current: v_n,
                below,
                count,
            });
        }
        let no_under =
            |s: &mut Self,
             loss: &mut dyn FnMut(usize) -> Result<f64>,
             output_error_loss: &mut dyn FnMut(usize) -> Result<f64>| {
                if !s.window_over_applies() {
                    return Ok(None);
                }
                if s.cfg.output_error {
                    if let Some(change) =
                        s.window_over_output_error(t, samples, output_error_loss)?
                    {
                        return Ok(change);
                    }
                }
                s.window_over(t, samples, v_n, loss)
            };
        if n >= c.n_max {
            return no_under(self, loss, output_error_loss);
        }
        let v_max = loss(c.n_max)?;
        let floor = c.j_zm.max(c.j_znl) * self.threshold_scale()
            + NOISE_SUM_FACTOR * samples as f64 * self.noise_floor;
        if !(v_n > floor && v_max < c.lookahead_ratio * v_n) {
            return no_under(self, loss, output_error_loss);
        }
        // Within the bound, and a ratio better than the current order: a
        // window whose loss is tiny in absolute terms (a small step, a
        // probing signal) still needs the order that explains it.
        let enough = floor
            .min(c.lookahead_ratio * v_n)
            .max(v_max / c.lookahead_ratio);
        let cap = (n + c.dum).min(c.n_max);
        let mut to = cap;
        let mut v_to = None;
        for k in n + 1..=cap {
            let v_k = loss(k)?;
            if v_k <= enough {
                to = k;
                v_to = Some(v_k);
                break;
            }
        }
        self.proven_order = self.proven_order.max(to);
        self.modelling = Modelling::Under;
        let needed = match v_to {
            Some(v) => format!("V_{to} = {v:.3e} is the first within it"),
            None => format!("no order up to n + DUM = {cap} is within it"),
        };
        let guard = format!(
            "under (least squares over the last {samples} samples): V_{n} = {v_n:.3e} > {floor:.1e} and V_{} = {v_max:.3e} < {:e}·V_{n}; {needed}",
            c.n_max, c.lookahead_ratio,
        );
        let (j, j_dot) = (self.cost.j, self.cost.j_dot);
        // The saturation rule reads over indications only; an under finding
        // is executed as it is.
        Ok(self.change(t, Modelling::Under, &guard, j, j_dot, to - n))
    }

    /// Whether the window over-modelling test runs with the look-ahead: with
    /// the noise estimate on, a noise level to judge against, and an order
    /// above the lowest one allowed.
    fn window_over_applies(&self) -> bool {
        self.cfg.noise_estimate && self.noise_std() > 0.0 && self.order > self.window_over_floor()
    }

    /// The lowest order the window over-modelling test may go to.
    fn window_over_floor(&self) -> usize {
        self.cfg
            .n_min
            .max(self.proven_order)
            .max(self.runaway_order)
    }

    /// The window over-modelling test on output-error losses (ours,
    /// [`ModConfig::output_error`]), tried before the least-squares one.
    /// With s² = σ̂², n the current order, l the lowest allowed order (as in
    /// `window_over` below), W_k the output-error loss of order k over the
    /// window made monotone (W_k = min of the losses of orders l..=k: an
    /// order-k model holds every lower one, so a larger W_k is a local
    /// minimum of its fit), and the reference order m = min(n, ⌊rows /
    /// (3·[`OUTPUT_ERROR_ROWS_PER_PARAMETER`])⌋):
    ///
    /// - it applies when m > l and the reference explains the window to
    ///   the noise, W_m ≤ s² q(rows − 3m) (white residuals of the estimated
    ///   level; a nonlinear plant's simulation error, or a window too short
    ///   for n, fails this and leaves the decision to the least-squares
    ///   test);
    /// - its bounds stand on s_m² = W_m / (rows − 3m), the reference's own
    ///   residual variance (unbiased once W_m is within the noise, where
    ///   σ̂, order n_max's least-squares residual, still carries the
    ///   equation error's colour);
    /// - it decides when the window is informative, W_l − W_m > s_m²
    ///   q(3(m − l)): the smallest k in [l, m) with n − k a multiple of DOM
    ///   and W_k − W_m ≤ s_m² q(3(m − k)) is the order the window
    ///   justifies; with none, m itself when m < n (rounded up to n's DOM
    ///   grid), else no change. The change is executed at once, as the
    ///   least-squares test's.
    ///
    /// `None`: the test does not apply (the least-squares test runs);
    /// `Some(change)` its decision, which may be no change.
    fn window_over_output_error(
        &mut self,
        t: f64,
        samples: usize,
        loss: &mut dyn FnMut(usize) -> Result<f64>,
    ) -> Result<Option<Option<OrderChange>>> {
        let n = self.order;
        let lowest = self.window_over_floor();
        let m = n.min(samples / (3 * OUTPUT_ERROR_ROWS_PER_PARAMETER));
        if m <= lowest {
            return Ok(None);
        }
        let dom = self.cfg.dom.max(1);
        let alpha = self.cfg.false_alarm;
        // `loss` is memoised by the caller ([`Self::lookahead`]).
        let mut monotone = |k: usize| -> Result<f64> {
            let mut least = f64::INFINITY;
            for j in lowest..=k {
                least = least.min(loss(j)?);
            }
            Ok(least)
        };
        let v_ref = monotone(m)?;
        let residual_bound = self.noise_std().powi(2)
            * chi2_upper_quantile(samples.saturating_sub(3 * m).max(1), alpha);
        if !(v_ref <= residual_bound) {
            return Ok(None);
        }
        // The reference's own residual variance: unbiased once it is
        // within the noise, where σ̂ (order n_max's least-squares residual)
        // carries the equation error's colour.
        let s2 = v_ref / samples.saturating_sub(3 * m).max(1) as f64;
        let bound = |orders: usize| s2 * chi2_upper_quantile(3 * orders, alpha);
        let v_low = monotone(lowest)?;
        if !(v_low - v_ref > bound(m - lowest)) {
            return Ok(None);
        }
        let mut target = None;
        for k in (lowest..m).filter(|k| (n - k) % dom == 0) {
            let v_k = monotone(k)?;
            if v_k - v_ref <= bound(m - k) {
                target = Some((k, v_k));
                break;
            }
        }
        if target.is_none() && m < n {
            let k = n - dom * ((n - m) / dom);
            if k < n {
                target = Some((k, monotone(k)?));
            }
        }
        let Some((k, v_k)) = target else {
            return Ok(Some(None));
        };
        self.modelling = Modelling::Over;
        let sigma = self.noise_std();
        let guard = if k < m {
            format!(
                "over (output error over the last {samples} samples): W_{k} − W_{m} = {:.3e} ≤ s_{m}²·χ²_(1−{alpha})({}) = {:.3e} (s_{m} = {:.2e}), W_{m} = {v_ref:.3e} within the noise's {residual_bound:.3e} (σ̂ = {sigma:.2e}), the window informative (W_{lowest} = {v_low:.3e})",
                v_k - v_ref,
                3 * (m - k),
                bound(m - k),
                s2.sqrt(),
            )
        } else {
            format!(
                "over (output error over the last {samples} samples): order {m}, the largest these rows allow, explains them within the noise (W_{m} = {v_ref:.3e} ≤ {residual_bound:.3e}, σ̂ = {sigma:.2e}; W_{lowest} = {v_low:.3e}) and no lower order on the DOM grid does; to {k}",
            )
        };
        let (j, j_dot) = (self.cost.j, self.cost.j_dot);
        let before = self.state;
        let change = self.change(t, Modelling::Over, &guard, j, j_dot, n - k);
        if change.is_none() {
            self.state = before;
        }
        Ok(Some(change))
    }

    /// The window over-modelling test (ours, with the look-ahead when it
    /// finds no under-modelling): with s² = σ̂² the noise level, V_k the
    /// window's least-squares losses and q(d) the (1 − α) quantile of χ²(d)
    /// (α = [`ModConfig::false_alarm`]; Wilson–Hilferty), the lowest allowed order l = max(n_min, the
    /// proven order, the order a runaway went to):
    ///
    /// - the window must be informative: V_l − V_n > s² q(2(n − l)), the
    ///   lowest order significantly worse than the current one (a quiet
    ///   window, which the lowest order fits as well as any, decides
    ///   nothing: the test never goes to l on the evidence of a window l
    ///   explains);
    /// - the smallest k in [l, n) with V_k − V_n ≤ s² q(2(n − k)) — k
    ///   explains the window as well as n up to the noise — shows the
    ///   orders above k unjustified: over-modelling, executed at once, to k
    ///   (a finding on a window of data, like the look-ahead's).
    fn window_over(
        &mut self,
        t: f64,
        samples: usize,
        v_n: f64,
        loss: &mut dyn FnMut(usize) -> Result<f64>,
    ) -> Result<Option<OrderChange>> {
        let n = self.order;
        let lowest = self.window_over_floor();
        let s2 = self.noise_std().powi(2);
        let v_low = loss(lowest)?;
        let alpha = self.cfg.false_alarm;
        let bound = |d: usize| s2 * chi2_upper_quantile(d, alpha);
        if !(v_low - v_n > bound(2 * (n - lowest))) {
            return Ok(None);
        }
        let mut target = None;
        for k in lowest..n {
            let v_k = loss(k)?;
            if v_k - v_n <= bound(2 * (n - k)) {
                target = Some((k, v_k));
                break;
            }
        }
        let Some((k, v_k)) = target else {
            return Ok(None);
        };
        self.modelling = Modelling::Over;
        let guard = format!(
            "over (least squares over the last {samples} samples): V_{k} − V_{n} = {:.3e} ≤ σ̂²·χ²_(1−{alpha})({}) = {:.3e} (σ̂ = {:.2e}), the window informative (V_{lowest} = {v_low:.3e})",
            v_k - v_n,
            2 * (n - k),
            bound(2 * (n - k)),
            s2.sqrt(),
        );
        let (j, j_dot) = (self.cost.j, self.cost.j_dot);
        let before = self.state;
        let change = self.change(t, Modelling::Over, &guard, j, j_dot, n - k);
        if change.is_none() {
            self.state = before;
        }
        Ok(change)
    }

    /// The smallest order an informative window has shown necessary
    /// ([`lookahead`](Self::lookahead)); 0 before any. Decreases stop there.
    pub fn proven_order(&self) -> usize {
        self.proven_order
    }

    /// Whether the caller should now check the estimated model for common
    /// factors and report with [`structure`](Self::structure): once per
    /// epoch, when correct modelling has been verified (Converged) and
    /// [`ModConfig::cancellation_tolerance`] > 0.
    pub fn structure_check_due(&self) -> bool {
        !self.structure_checked
            && self.cfg.enabled
            && self.cfg.cancellation_tolerance > 0.0
            && matches!(self.state, ModState::Converged | ModState::Watching)
            && self.t_c.is_some_and(|t_c| self.t_order() >= t_c)
    }

    /// The result of the check [`structure_check_due`](Self::structure_check_due)
    /// asked for: `cancelled` pole–zero pairs of B̂/Â closer than the
    /// tolerance, the closest at `closest`. Any pair is an over-modelling
    /// indication, executed at once (a structural finding, not a run of
    /// samples, so there is no K_wait to run): the order drops by
    /// min(DOM, `cancelled`) within [n_min, n_max] — a common factor of
    /// degree k makes the model k orders too high, and no more — unless
    /// the epoch's look-ahead window, with the noise estimate on, showed
    /// those orders necessary: V_{n−k} − V_n above [`PAIR_EVIDENCE`] times
    /// the noise's bound σ̂²·χ²_{1−α}(2k) on it says the pair is the plant's
    /// own, not a common factor, and nothing changes.
    pub fn structure(&mut self, t: f64, cancelled: usize, closest: f64) -> Option<OrderChange> {
        self.structure_checked = true;
        if cancelled == 0 {
            return None;
        }
        let n = self.order;
        let step = n - self.lowered(cancelled.min(self.cfg.dom));
        if let Some(w) = self
            .window_evidence
            .filter(|w| w.order == n && step >= 1 && step <= w.count)
        {
            // The epoch's look-ahead window shows the orders the pairs would
            // remove necessary: the pair is the plant's own.
            let v_k = w.below[step - 1];
            let bound =
                self.noise_std().powi(2) * chi2_upper_quantile(2 * step, self.cfg.false_alarm);
            if v_k - w.current > PAIR_EVIDENCE * bound {
                return None;
            }
        }
        self.modelling = Modelling::Over;
        let guard = format!(
            "over (estimated model): {cancelled} pole–zero pair(s) of B̂/Â closer than {:e}, the closest {closest:.2e}",
            self.cfg.cancellation_tolerance
        );
        let (j, j_dot) = (self.cost.j, self.cost.j_dot);
        let before = self.state;
        let change = self.change(
            t,
            Modelling::Over,
            &guard,
            j,
            j_dot,
            cancelled.min(self.cfg.dom),
        );
        if change.is_none() {
            // At n_min: nothing to execute; the state stays as it was
            // (Watching or Converged).
            self.state = before;
        }
        change
    }

    /// The guards and transitions for one sample with the epoch's J, J̇.
    fn evaluate(&mut self, t: f64, j: f64, j_dot: f64) -> Option<OrderChange> {
        let tt = self.t_order();
        let c = self.cfg;
        if self.t_c.is_none()
            && ((tt >= c.t_c_min && j_dot <= self.jdot_threshold(c.jdot_zm)) || tt >= c.t_c_max)
        {
            self.t_c = Some(tt.clamp(c.t_c_min, c.t_c_max));
        }
        let converged = matches!(self.state, ModState::Converged);
        let (mut indication, guard) = self.indication(tt, j, j_dot, converged);
        if indication == Modelling::Over && c.noise_estimate {
            // In Converged, T_C has passed: this is the zero-slope rule.
            if converged {
                self.reopen();
                return None;
            }
            if self.reopened {
                indication = Modelling::Undecided;
            }
        }
        self.modelling = indication;
        match (indication, self.state) {
            (Modelling::Under | Modelling::Over, ModState::Pending { kind, count })
                if kind == indication =>
            {
                if count.saturating_add(1) >= c.k_wait.max(1) {
                    return self.change(t, indication, guard, j, j_dot, c.step(indication));
                }
                self.state = ModState::Pending {
                    kind,
                    count: count.saturating_add(1),
                };
            }
            (Modelling::Under | Modelling::Over, _) => {
                if c.k_wait <= 1 {
                    return self.change(t, indication, guard, j, j_dot, c.step(indication));
                }
                self.state = ModState::Pending {
                    kind: indication,
                    count: 1,
                };
            }
            (Modelling::Correct, _) => self.state = ModState::Converged,
            (Modelling::Undecided, ModState::Pending { .. }) => {
                self.state = if converged {
                    ModState::Converged
                } else {
                    ModState::Watching
                }
            }
            (Modelling::Undecided, _) => {}
        }
        None
    }

    fn indication(
        &self,
        tt: f64,
        j: f64,
        j_dot: f64,
        converged: bool,
    ) -> (Modelling, &'static str) {
        let c = &self.cfg;
        let zero_phase = self.t_c.is_some_and(|t_c| tt >= t_c);
        let (jt, jdt) = (|b| self.j_threshold(b), |b| self.jdot_threshold(b));
        if (tt <= c.t_u
            || converged
            || matches!(
                self.state,
                ModState::Pending {
                    kind: Modelling::Under,
                    ..
                }
            ))
            && j >= jt(c.j_ru)
            && j_dot >= jdt(c.jdot_ru)
        {
            return (Modelling::Under, "under: J ≥ J_RU and J̇ ≥ J̇_RU");
        }
        let (j_correct, jdot_correct) = (jt(c.j_zm.max(c.j_znl)), jdt(c.jdot_zm.max(c.jdot_znl)));
        if zero_phase && c.under_after_t_c && j >= jt(c.j_ru) && j_dot > jdot_correct {
            return (Modelling::Under, "under (t ≥ T_C): J ≥ J_RU and J̇ > J̇_Zm");
        }
        if !zero_phase && j >= jt(c.j_ro) && j_dot >= jdt(c.jdot_ro) {
            return (Modelling::Over, "over (t < T_C): J ≥ J_RO and J̇ ≥ J̇_RO");
        }
        if zero_phase && j >= jt(c.j_zo) && j_dot >= jdt(c.jdot_zo) {
            return (Modelling::Over, "over (t ≥ T_C): J ≥ J_ZO and J̇ ≥ J̇_ZO");
        }
        if zero_phase && j <= j_correct && j_dot <= jdot_correct {
            return (
                Modelling::Correct,
                "correct (t ≥ T_C): J ≤ J_Zm and J̇ ≤ J̇_Zm",
            );
        }
        (Modelling::Undecided, "")
    }

    /// The order a decrease by `amount` goes to: within n_min, and not
    /// below an order the look-ahead has shown necessary.
    fn lowered(&self, amount: usize) -> usize {
        self.order
            .saturating_sub(amount)
            .max(self.cfg.n_min)
            .max(self.proven_order.min(self.order))
    }

    fn change(
        &mut self,
        t: f64,
        kind: Modelling,
        guard: &str,
        j: f64,
        j_dot: f64,
        amount: usize,
    ) -> Option<OrderChange> {
        let c = self.cfg;
        let saturation = self.saturation_fraction();
        let mut amount = amount;
        let (kind, read_as) = if kind == Modelling::Over && saturation > c.over_saturation_limit {
            self.modelling = Modelling::Under;
            amount = c.dum;
            (
                Modelling::Under,
                format!(
                    "; read as under: the input sat at a limit in {:.0} % of the epoch (> {:.0} %)",
                    100.0 * saturation,
                    100.0 * c.over_saturation_limit
                ),
            )
        } else {
            (kind, String::new())
        };
        let from = self.order;
        let to = match kind {
            Modelling::Under => (from + amount).min(c.n_max),
            _ => self.lowered(amount),
        };
        if to == from {
            // At a bound there is nothing to execute: keep watching the same epoch.
            self.state = ModState::Watching;
            return None;
        }
        let reason = format!(
            "{guard} (J = {j:.3e}, J̇ = {j_dot:.3e}, t_order = {:.3} s){read_as}",
            self.t_order()
        );
        self.order = to;
        self.reopened = false;
        self.new_epoch();
        let wait = if kind == Modelling::Under {
            c.nudt
        } else {
            c.nodt
        };
        self.state = if wait == 0 {
            ModState::Watching
        } else {
            ModState::Settling { remaining: wait }
        };
        Some(OrderChange {
            t,
            from,
            to,
            reason,
        })
    }
}

impl crate::snapshot::Save for ModOrder {
    fn save(&self, w: &mut crate::snapshot::SnapshotWriter) {
        match self.state {
            ModState::Settling { remaining } => {
                w.usize(0);
                w.usize(remaining);
            }
            ModState::Watching => w.usize(1),
            ModState::Pending { kind, count } => {
                w.usize(2);
                w.usize(modelling_code(kind));
                w.usize(count);
            }
            ModState::Converged => w.usize(3),
        }
        w.usize(self.order);
        w.usize(self.steps);
        w.usize(self.saturated_steps);
        w.usize(self.runaway_steps);
        w.f64(self.noise_gain);
        w.f64(self.noise_floor);
        w.f64(self.noise_j);
        self.cost.save(w);
        w.opt_f64(self.t_c);
        w.usize(modelling_code(self.modelling));
        w.bool(self.structure_checked);
        w.bool(self.lookahead_checked);
        match self.window_evidence {
            None => w.bool(false),
            Some(e) => {
                w.bool(true);
                w.usize(e.order);
                w.f64(e.current);
                w.usize(e.count);
                for v in e.below {
                    w.f64(v);
                }
            }
        }
        w.usize(self.lookahead_after);
        w.opt_usize(self.handover_lookahead);
        w.bool(self.reopened);
        w.usize(self.proven_order);
        w.f64(self.setpoint_peak);
        w.f64(self.noise_estimate);
        w.usize(self.since_noise_estimate);
        w.usize(self.runaway_order);
        w.bool(self.saturation_raised);
        w.usize(self.block_start.0);
        w.usize(self.block_start.1);
    }
}

fn modelling_code(m: Modelling) -> usize {
    match m {
        Modelling::Undecided => 0,
        Modelling::Under => 1,
        Modelling::Over => 2,
        Modelling::Correct => 3,
    }
}

fn modelling_from(code: usize) -> Result<Modelling> {
    Ok(match code {
        0 => Modelling::Undecided,
        1 => Modelling::Under,
        2 => Modelling::Over,
        3 => Modelling::Correct,
        v => return Err(Error::invalid("snapshot.mod.modelling", v, "unknown code")),
    })
}

impl crate::snapshot::Restore for ModOrder {
    fn restore(&mut self, r: &mut crate::snapshot::SnapshotReader<'_>) -> Result<()> {
        self.state = match r.usize()? {
            0 => ModState::Settling {
                remaining: r.usize()?,
            },
            1 => ModState::Watching,
            2 => ModState::Pending {
                kind: modelling_from(r.usize()?)?,
                count: r.usize()?,
            },
            3 => ModState::Converged,
            v => return Err(Error::invalid("snapshot.mod.state", v, "unknown state")),
        };
        self.order = r.usize()?;
        self.steps = r.usize()?;
        self.saturated_steps = r.usize()?;
        if self.saturated_steps > self.steps {
            return Err(Error::invalid(
                "snapshot.mod.saturated_steps",
                self.saturated_steps,
                format!("must be ≤ the epoch's {} samples", self.steps),
            ));
        }
        self.runaway_steps = r.usize()?;
        self.noise_gain = r.f64()?;
        self.noise_floor = r.f64()?;
        self.noise_j = r.f64()?;
        self.cost.restore(r)?;
        self.t_c = r.opt_f64()?;
        self.modelling = modelling_from(r.usize()?)?;
        self.structure_checked = r.bool()?;
        self.lookahead_checked = r.bool()?;
        self.window_evidence = if r.bool()? {
            let order = r.usize()?;
            let current = r.f64()?;
            let count = r.usize()?;
            let mut below = [0.0; EVIDENCE_ORDERS];
            for v in &mut below {
                *v = r.f64()?;
            }
            if count > EVIDENCE_ORDERS || count >= order.max(1) {
                return Err(Error::invalid(
                    "snapshot.mod.window_evidence",
                    count,
                    format!("must be ≤ {EVIDENCE_ORDERS} and below the order {order}"),
                ));
            }
            Some(WindowEvidence {
                order,
                current,
                below,
                count,
            })
        } else {
            None
        };
        self.lookahead_after = r.usize()?;
        let handover_lookahead = r.opt_usize()?;
        if let Some(wait) = handover_lookahead.filter(|w| *w > self.cfg.nodt) {
            return Err(Error::invalid(
                "snapshot.mod.handover_lookahead",
                wait,
                format!("must be ≤ NODT = {}", self.cfg.nodt),
            ));
        }
        self.handover_lookahead = handover_lookahead;
        self.reopened = r.bool()?;
        self.proven_order = r.usize()?;
        self.setpoint_peak = r.f64()?;
        self.noise_estimate = r.f64()?;
        self.noise_level = self.chosen_noise_level();
        self.since_noise_estimate = r.usize()?;
        self.runaway_order = r.usize()?;
        self.saturation_raised = r.bool()?;
        self.block_start = (r.usize()?, r.usize()?);
        let (start, saturated_at_start) = self.block_start;
        if start > self.steps || saturated_at_start > start.min(self.saturated_steps) {
            return Err(Error::invalid(
                "snapshot.mod.block_start",
                format!("{start}, {saturated_at_start}"),
                format!(
                    "must be at most the epoch's {} samples, {} of them saturated",
                    self.steps, self.saturated_steps
                ),
            ));
        }
        if !(self.cfg.n_min..=self.cfg.n_max).contains(&self.order) {
            return Err(Error::invalid(
                "snapshot.mod.order",
                self.order,
                format!(
                    "must lie in [mod.n_min, mod.n_max] = [{}, {}]",
                    self.cfg.n_min, self.cfg.n_max
                ),
            ));
        }
        // Counters a step increments: a restored one stays far below overflow.
        let counters = [
            ("snapshot.mod.steps", self.steps),
            ("snapshot.mod.saturated_steps", self.saturated_steps),
        ];
        if let Some((name, v)) = counters.into_iter().find(|(_, v)| *v > MAX_RESTORED_COUNT) {
            return Err(Error::invalid(
                name,
                v,
                format!("must be ≤ {MAX_RESTORED_COUNT}"),
            ));
        }
        if self.runaway_order > self.cfg.n_max {
            return Err(Error::invalid(
                "snapshot.mod.runaway_order",
                self.runaway_order,
                format!("must be ≤ mod.n_max = {}", self.cfg.n_max),
            ));
        }
        for (name, v, least) in [
            ("snapshot.mod.noise_gain", self.noise_gain, 1.0),
            ("snapshot.mod.noise_floor", self.noise_floor, 0.0),
            ("snapshot.mod.noise_j", self.noise_j, 0.0),
            ("snapshot.mod.setpoint_peak", self.setpoint_peak, 0.0),
            ("snapshot.mod.noise_estimate", self.noise_estimate, 0.0),
        ] {
            if !(v.is_finite() && v >= least) {
                return Err(Error::invalid(
                    name,
                    v,
                    format!("must be finite and ≥ {least}"),
                ));
            }
        }
        self.scale = self.compute_scale();
        Ok(())
    }
}
