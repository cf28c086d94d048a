//! ARX structure selection over a grid of (na, nb, nk), the way MATLAB's
//! `arxstruc`/`selstruc`/`delayest` and a practitioner do it on real logs:
//!
//! A(q) y(t) = B(q) u(t − nk) + e(t),
//! A = 1 + a₁q⁻¹ + … + a_na q⁻ⁿᵃ,  B = b₁ + b₂q⁻¹ + … + b_nb q⁻⁽ⁿᵇ⁻¹⁾,
//!
//! so `nk` is the lag of the first input term (nk = 1: u(t − 1), the
//! thesis's convention; nk = 0: direct feedthrough). Every structure of
//! the grid is estimated by least squares on the same samples (those from
//! the largest lag of the grid on), so their costs compare.
//!
//! One pass over the data builds the lagged products of y and u that every
//! structure's normal equations are a sub-matrix of (the sums for one lag
//! difference slide from one lag to the next in O(1)), so the grid costs
//! O(N · lags + structures · d³) rather than O(N · structures · d²).
//!
//! Per structure it reports the estimation loss, AIC, BIC and FPE, the
//! Cholesky conditioning, and on validation data the one-step prediction
//! RMS, the simulation RMS and fit % (100 (1 − ‖y − ŷ‖/‖y − ȳ‖), MATLAB
//! `compare`'s NRMSE fit; a simulation that leaves every bound is reported
//! as diverged). Picks: AIC, BIC, FPE, validation one-step, validation fit,
//! and the **parsimonious pick**: the smallest structure (na + nb) whose
//! validation one-step RMS is within `tolerance` % (default 1 %) of the
//! best's — the knee of the validation curve. It is judged on the one-step
//! prediction because that is the predictor an ARX model is (its
//! equation-error criterion); the simulation fit also weighs how the noise
//! model 1/A colours the output, which moves over-modelled structures by
//! chance. On the 50 simulated ARX logs of `tests/structure.rs` the rule
//! finds the true (na, nb, nk) in 48 (the same rule on the simulation fit:
//! 45; BIC on the estimation data: 47; AIC: 31). The delay estimate is
//! `delayest`'s: the nk that minimises the loss of a fixed ARX(2, 2).

use crate::error::{Error, Result};
use serde::Serialize;

/// The grid: inclusive ranges of na, nb and nk.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Grid {
    /// Poles: na from `.0` to `.1`.
    pub na: (usize, usize),
    /// Input terms: nb from `.0` to `.1` (≥ 1).
    pub nb: (usize, usize),
    /// Lag of the first input term.
    pub nk: (usize, usize),
    /// Only the structures with na = nb (the `--orders` shorthand).
    pub diagonal: bool,
}

/// One of a structure's three numbers, na, nb or nk (serialised as
/// `"na"`, `"nb"`, `"nk"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum GridAxis {
    /// Poles.
    Na,
    /// Input terms.
    Nb,
    /// Lag of the first input term.
    Nk,
}

impl Grid {
    /// Which of a structure's na, nb and nk is the largest value the grid
    /// offers, where it offers more than one: a pick there may have been
    /// cut short by the grid, and a wider one may fit better.
    ///
    /// ```
    /// use gpcmod::study::structure::{Grid, GridAxis};
    /// let g = Grid { na: (1, 6), nb: (1, 6), nk: (1, 1), diagonal: false };
    /// assert_eq!(g.edges_of(6, 3, 1), [GridAxis::Na]);
    /// assert!(g.edges_of(5, 3, 1).is_empty());
    /// ```
    pub fn edges_of(&self, na: usize, nb: usize, nk: usize) -> Vec<GridAxis> {
        [
            (GridAxis::Na, na, self.na),
            (GridAxis::Nb, nb, self.nb),
            (GridAxis::Nk, nk, self.nk),
        ]
        .into_iter()
        .filter(|(_, v, (lo, hi))| hi > lo && v == hi)
        .map(|(axis, ..)| axis)
        .collect()
    }
}

/// Study parameters. `Default`: na, nb 1..=4, nk 1..=1, tolerance 1 %,
/// delay model ARX(2, 2), residual tests over 25 lags, simulation over at
/// most 10⁵ validation samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StructureConfig {
    /// The structures.
    pub grid: Grid,
    /// The parsimonious pick's tolerance: how much larger than the best a
    /// structure's validation one-step RMS may be [%].
    pub tolerance: f64,
    /// (na, nb) of the delay estimate's model.
    pub delay_model: (usize, usize),
    /// Lags of the residual whiteness and cross-correlation tests.
    pub residual_lags: usize,
    /// The longest validation simulation \[samples\] (its cost is per
    /// structure and sample; the one-step figures use all the data).
    pub max_simulation: usize,
    /// Terms every structure fits besides A and B: 0 none, 1 a constant c,
    /// 2 a line c + c′·t (y(t) = … + c + c′ t). Detrended data need the
    /// terms of their detrending: sample means (lines) satisfy the model's
    /// static relation only up to edge terms of order lag·|y|/N, and a
    /// plant of high DC gain under little noise would fit that leftover
    /// offset with extra poles. They count as parameters in AIC, BIC, FPE.
    pub offset_terms: usize,
    /// The data are closed-loop: u(t) was computed by a controller from
    /// y(t) (and w(t)). Structures with nk = 0 are then estimated and
    /// reported but left out of the picks and the delay estimate: a direct
    /// term u(t) → y(t) fits the controller's feedback, not the plant (the
    /// direct method of closed-loop identification needs a delay in the
    /// loop; Ljung, *System Identification*, 1999, on closed-loop
    /// experiments). Default `false`.
    pub closed_loop: bool,
}

impl Default for StructureConfig {
    fn default() -> Self {
        StructureConfig {
            grid: Grid {
                na: (1, 4),
                nb: (1, 4),
                nk: (1, 1),
                diagonal: false,
            },
            tolerance: 1.0,
            delay_model: (2, 2),
            residual_lags: 25,
            max_simulation: 100_000,
            offset_terms: 0,
            closed_loop: false,
        }
    }
}

/// Input and output samples of one experiment.
#[derive(Debug, Clone, Copy)]
pub struct Data<'a> {
    /// u(0), u(1), …
    pub u: &'a [f64],
    /// y(0), y(1), … (as long as `u`)
    pub y: &'a [f64],
    /// The sample index of u(0), y(0) on the experiment's clock: what the
    /// ramp of `offset_terms = 2` counts from (validation data cut from
    /// the end of a log continue its clock).
    pub origin: usize,
}

/// A structure's figures on validation data.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Validation {
    /// RMS of the one-step prediction error.
    pub one_step_rms: f64,
    /// NRMSE fit of the one-step prediction [%].
    pub one_step_fit: f64,
    /// RMS of the simulation error; `None` if the simulation diverged.
    pub simulation_rms: Option<f64>,
    /// NRMSE fit of the simulation [%]; `None` if it diverged.
    pub fit: Option<f64>,
    /// The simulation left 10⁶ × the data's range or became non-finite.
    pub diverged: bool,
}

/// One structure's results.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StructureResult {
    /// Poles.
    pub na: usize,
    /// Input terms.
    pub nb: usize,
    /// Lag of the first input term.
    pub nk: usize,
    /// Sum of squared residuals on the estimation data.
    pub loss: f64,
    /// AIC = N ln(loss/N) + 2d.
    pub aic: f64,
    /// BIC = N ln(loss/N) + d ln N.
    pub bic: f64,
    /// FPE = (loss/N)(N + d)/(N − d).
    pub fpe: f64,
    /// Smallest over largest squared Cholesky pivot of the equilibrated
    /// normal equations: small = nearly collinear regressors.
    pub rcond: f64,
    /// [a₁…a_na, b₁…b_nb], then c and c′ if fitted.
    pub parameters: Vec<f64>,
    /// On validation data, if any.
    pub validation: Option<Validation>,
}

impl StructureResult {
    /// na + nb.
    pub fn size(&self) -> usize {
        self.na + self.nb
    }
    /// "(na, nb, nk)".
    pub fn label(&self) -> String {
        format!("({}, {}, {})", self.na, self.nb, self.nk)
    }
}

/// Indices into [`StructureStudy::structures`] of each criterion's pick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StructurePicks {
    /// argmin AIC.
    pub aic: usize,
    /// argmin BIC.
    pub bic: usize,
    /// argmin FPE.
    pub fpe: usize,
    /// argmin validation one-step RMS.
    pub validation_one_step: Option<usize>,
    /// argmax validation fit.
    pub validation_fit: Option<usize>,
    /// The smallest na + nb whose validation one-step RMS is within the
    /// tolerance of the best (the best among those of that size).
    pub parsimonious: Option<usize>,
}

/// Residual whiteness and independence from the input (MATLAB `resid`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResidualTest {
    /// The structure tested (index into the structures).
    pub structure: usize,
    /// On which data: "validation" or "estimation".
    pub data: &'static str,
    /// Residual samples.
    pub samples: usize,
    /// The 99 % bound 2.576/√N on every normalised correlation.
    pub bound: f64,
    /// r_ee(τ)/r_ee(0), τ = 1..=lags.
    pub autocorrelation: Vec<f64>,
    /// r_ue(τ)/√(r_uu(0) r_ee(0)), τ = −lags..=lags (negative: e leads u,
    /// a sign of feedback).
    pub cross_correlation: Vec<f64>,
    /// How many autocorrelation lags lie beyond the bound.
    pub autocorrelation_beyond: usize,
    /// How many cross-correlation lags lie beyond the bound.
    pub cross_correlation_beyond: usize,
}

/// The result of a structure study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StructureStudy {
    /// The grid as run.
    pub grid: Grid,
    /// Estimation samples the losses are over (all structures alike).
    pub estimation_samples: usize,
    /// Validation samples the one-step figures are over.
    pub validation_samples: Option<usize>,
    /// Validation samples the simulation figures are over.
    pub simulation_samples: Option<usize>,
    /// Every structure: na ascending, then nb, then nk.
    pub structures: Vec<StructureResult>,
    /// The structures left out because even a QR factorisation of their
    /// regressors finds a column dependent on the others (to 10⁻¹⁰,
    /// relative): an input that does not excite them. As "(na, nb, nk)".
    pub ill_conditioned: Vec<String>,
    /// The structures whose normal equations were too ill-conditioned
    /// (a Cholesky pivot ≤ 10⁻¹²; squaring the regressors' condition) and
    /// were solved by a QR factorisation of the regressors instead, row
    /// block by row block: on a smooth, finely sampled log the lagged
    /// regressors of high orders are nearly collinear.
    pub solved_by_qr: usize,
    /// The picks.
    pub picks: StructurePicks,
    /// The parsimonious pick's tolerance on the one-step RMS [%].
    pub tolerance: f64,
    /// `delayest`: the nk minimising the estimation loss of ARX(na, nb) =
    /// `delay_model`.
    pub delay_estimate: usize,
    /// That model's loss per nk of the grid.
    pub delay_losses: Vec<(usize, f64)>,
    /// The residual tests of the parsimonious pick (or, without
    /// validation data, of the BIC pick).
    pub residuals: ResidualTest,
    /// Which of that pick's na, nb, nk lie on the grid's upper edge
    /// ([`Grid::edges_of`]): empty when the grid contains the pick.
    pub pick_on_edge: Vec<GridAxis>,
    /// Whether structures with nk = 0 were left out of the picks and the
    /// delay estimate ([`StructureConfig::closed_loop`] with nk = 0 in the
    /// grid).
    pub feedthrough_left_out: bool,
}

/// The largest lag any column of the grid (and the delay model) needs,
/// i.e. the first sample every structure can predict.
fn first_sample(cfg: &StructureConfig) -> (usize, usize, usize) {
    let g = cfg.grid;
    let na = g.na.1.max(cfg.delay_model.0);
    let nb = g.nb.1.max(cfg.delay_model.1);
    let last_u_lag = g.nk.1 + nb - 1;
    (na, last_u_lag, na.max(last_u_lag))
}

/// Σ_{t=t0}^{n−1} a(t − p) b(t − q) for every p in `pa`, q in `qb`,
/// indexed [p − pa.0][q − qb.0]: one O(n) sum per lag difference q − p,
/// slid from one p to the next.
fn lagged_products(
    a: &[f64],
    b: &[f64],
    pa: (usize, usize),
    qb: (usize, usize),
    t0: usize,
) -> Vec<Vec<f64>> {
    let n = a.len();
    let mut out = vec![vec![0.0; qb.1 - qb.0 + 1]; pa.1 - pa.0 + 1];
    let (dmin, dmax) = (qb.0 as isize - pa.1 as isize, qb.1 as isize - pa.0 as isize);
    for delta in dmin..=dmax {
        // The pairs (p, p + delta) inside both ranges, p ascending.
        let p_lo = (pa.0 as isize).max(qb.0 as isize - delta) as usize;
        let p_hi = (pa.1 as isize).min(qb.1 as isize - delta) as usize;
        if p_lo > p_hi {
            continue;
        }
        let q_of = |p: usize| (p as isize + delta) as usize;
        let mut sum: f64 = (t0..n).map(|t| a[t - p_lo] * b[t - q_of(p_lo)]).sum();
        for p in p_lo..=p_hi {
            if p > p_lo {
                // The window over s = t − p moves down by one.
                let s_in = t0 - p;
                let s_out = n - p;
                sum += a[s_in] * b[(s_in as isize - delta) as usize]
                    - a[s_out] * b[(s_out as isize - delta) as usize];
            }
            out[p - pa.0][q_of(p) - qb.0] = sum;
        }
    }
    out
}

/// The products every structure's normal equations are taken from, over
/// the samples t0..n of one data set. Column c < `ny` is y(t − c) (c = 0 is
/// y(t) itself), column `ny` + j is u(t − `u_lag0` − j), then the constant
/// 1 and the ramp t (on the experiment's clock).
struct Products {
    ny: usize,
    u_lag0: usize,
    m: Vec<Vec<f64>>,
    samples: usize,
    sum_y: f64,
}

impl Products {
    fn new(d: Data<'_>, na: usize, u_lags: (usize, usize), t0: usize) -> Self {
        let yy = lagged_products(d.y, d.y, (0, na), (0, na), t0);
        let uu = lagged_products(d.u, d.u, u_lags, u_lags, t0);
        let yu = lagged_products(d.y, d.u, (0, na), u_lags, t0);
        let ny = na + 1;
        let nu = u_lags.1 - u_lags.0 + 1;
        let (one, ramp) = (ny + nu, ny + nu + 1);
        let mut m = vec![vec![0.0; ramp + 1]; ramp + 1];
        let sums = |x: &[f64], lag: usize| {
            x[t0 - lag..x.len() - lag]
                .iter()
                .enumerate()
                .fold((0.0, 0.0), |(s, r), (k, v)| {
                    (s + v, r + (d.origin + t0 + k) as f64 * v)
                })
        };
        for c in 0..ny + nu {
            let (sum, ramped) = if c < ny {
                sums(d.y, c)
            } else {
                sums(d.u, u_lags.0 + c - ny)
            };
            (m[c][one], m[one][c], m[c][ramp], m[ramp][c]) = (sum, sum, ramped, ramped);
        }
        let (t_first, t_end) = ((d.origin + t0) as f64, (d.origin + d.y.len()) as f64);
        // Σ t and Σ t² over t_first..t_end.
        let s1 = |n: f64| n * (n - 1.0) / 2.0;
        let s2 = |n: f64| (n - 1.0) * n * (2.0 * n - 1.0) / 6.0;
        m[one][one] = t_end - t_first;
        m[one][ramp] = s1(t_end) - s1(t_first);
        m[ramp][one] = m[one][ramp];
        m[ramp][ramp] = s2(t_end) - s2(t_first);
        for i in 0..ny {
            for j in 0..ny {
                m[i][j] = if i <= j { yy[i][j] } else { yy[j][i] };
            }
            for j in 0..nu {
                m[i][ny + j] = yu[i][j];
                m[ny + j][i] = yu[i][j];
            }
        }
        for i in 0..nu {
            for j in 0..nu {
                m[ny + i][ny + j] = if i <= j { uu[i][j] } else { uu[j][i] };
            }
        }
        Products {
            ny,
            u_lag0: u_lags.0,
            sum_y: m[0][one],
            m,
            samples: d.y.len() - t0,
        }
    }

    /// The columns of structure (na, nb, nk): y lags 1..=na, u lags nk…,
    /// and the first `offset_terms` of (constant, ramp).
    fn columns(&self, na: usize, nb: usize, nk: usize, offset_terms: usize) -> Vec<usize> {
        let one = self.m.len() - 2;
        (1..=na)
            .chain((0..nb).map(|j| self.ny + nk - self.u_lag0 + j))
            .chain((0..offset_terms.min(2)).map(|k| one + k))
            .collect()
    }

    /// (Φᵀ Φ, Φᵀ y, yᵀ y) of `cols`.
    fn normal_equations(&self, cols: &[usize]) -> (Vec<Vec<f64>>, Vec<f64>, f64) {
        let g = cols
            .iter()
            .map(|&i| cols.iter().map(|&j| self.m[i][j]).collect())
            .collect();
        let b = cols.iter().map(|&i| self.m[0][i]).collect();
        (g, b, self.m[0][0])
    }

    /// Σ (y − ȳ)² over the samples, from yᵀy and Σ y.
    fn centred_sum(&self) -> f64 {
        (self.m[0][0] - self.sum_y * self.sum_y / self.samples as f64).max(f64::MIN_POSITIVE)
    }

    /// ‖y − Φθ‖² = yᵀy − 2θᵀΦᵀy + θᵀΦᵀΦθ, never below 0.
    fn residual_sum(&self, cols: &[usize], theta: &[f64]) -> f64 {
        let (g, b, yy) = self.normal_equations(cols);
        let mut quad = 0.0;
        for (i, ti) in theta.iter().enumerate() {
            for (j, tj) in theta.iter().enumerate() {
                quad += ti * g[i][j] * tj;
            }
        }
        let cross: f64 = theta.iter().zip(&b).map(|(t, b)| t * b).sum();
        (yy - 2.0 * cross + quad).max(0.0)
    }
}

/// Solves g θ = b by Cholesky of the equilibrated matrix D⁻½ g D⁻½
/// (D = diag g, so that a ramp column of size t² and a signal column of
/// size y² weigh alike); `None` if it is not numerically positive definite
/// (a pivot ≤ 10⁻¹²). Also returns the ratio of the smallest to the largest
/// squared pivot of the equilibrated matrix.
fn cholesky_solve(mut g: Vec<Vec<f64>>, b: &[f64]) -> Option<(Vec<f64>, f64)> {
    let d = b.len();
    let scale: Vec<f64> = (0..d).map(|i| g[i][i].sqrt()).collect();
    if scale.iter().any(|s| !(*s > 0.0 && s.is_finite())) {
        return None;
    }
    for i in 0..d {
        for j in 0..d {
            g[i][j] /= scale[i] * scale[j];
        }
    }
    let (mut pmin, mut pmax) = (f64::INFINITY, 0.0f64);
    for j in 0..d {
        let mut s = g[j][j];
        for k in 0..j {
            s -= g[j][k] * g[j][k];
        }
        if !(s > 1e-12) {
            return None;
        }
        pmin = pmin.min(s);
        pmax = pmax.max(s);
        let l = s.sqrt();
        g[j][j] = l;
        for i in j + 1..d {
            let mut s = g[i][j];
            for k in 0..j {
                s -= g[i][k] * g[j][k];
            }
            g[i][j] = s / l;
        }
    }
    let mut x: Vec<f64> = b.iter().zip(&scale).map(|(b, s)| b / s).collect();
    for i in 0..d {
        for k in 0..i {
            x[i] -= g[i][k] * x[k];
        }
        x[i] /= g[i][i];
    }
    for i in (0..d).rev() {
        for k in i + 1..d {
            x[i] -= g[k][i] * x[k];
        }
        x[i] /= g[i][i];
    }
    for (x, s) in x.iter_mut().zip(&scale) {
        *x /= s;
    }
    Some((x, pmin / pmax))
}

/// Rows of regressors one QR block takes (memory: rows × parameters).
const QR_BLOCK: usize = 2048;

/// Least squares of structure (na, nb, nk) by Householder QR of its
/// regressors (columns scaled by their norms from `p`), one block of rows
/// at a time on top of the previous block's R (so memory stays at
/// `QR_BLOCK` rows): (θ, (min |R_jj| / max |R_jj|)²), or `None` if a
/// column is dependent to `least_squares::DEPENDENT`.
fn qr_solve(
    d: Data<'_>,
    p: &Products,
    (na, nb, nk): (usize, usize, usize),
    offset_terms: usize,
    t0: usize,
) -> Option<(Vec<f64>, f64)> {
    use faer::Mat;
    let cols = p.columns(na, nb, nk, offset_terms);
    let k = cols.len();
    let norms: Vec<f64> = cols.iter().map(|&c| p.m[c][c].sqrt()).collect();
    if norms.iter().any(|n| !(*n > 0.0 && n.is_finite())) {
        return None;
    }
    let entry = |t: usize, j: usize| -> f64 {
        let v = if j < na {
            d.y[t - 1 - j]
        } else if j < na + nb {
            d.u[t - nk - (j - na)]
        } else if j == na + nb {
            1.0
        } else {
            (d.origin + t) as f64
        };
        v / norms[j]
    };
    let mut r = Mat::<f64>::zeros(0, k + 1);
    let mut t = t0;
    while t < d.y.len() {
        let end = (t + QR_BLOCK).min(d.y.len());
        let prev = r.nrows();
        let stacked = Mat::<f64>::from_fn(prev + end - t, k + 1, |i, j| {
            if i < prev {
                r[(i, j)]
            } else if j == k {
                d.y[t + i - prev]
            } else {
                entry(t + i - prev, j)
            }
        });
        let qr = stacked.qr();
        let thin = qr.thin_R();
        r = Mat::from_fn(thin.nrows(), k + 1, |i, j| thin[(i, j)]);
        t = end;
    }
    if r.nrows() < k + 1 {
        return None;
    }
    let diag: Vec<f64> = (0..k).map(|j| r[(j, j)].abs()).collect();
    if diag
        .iter()
        .any(|v| !(*v > crate::estimate::least_squares::DEPENDENT))
    {
        return None;
    }
    let mut theta = vec![0.0; k];
    for i in (0..k).rev() {
        let mut v = r[(i, k)];
        for j in i + 1..k {
            v -= r[(i, j)] * theta[j];
        }
        theta[i] = v / r[(i, i)];
    }
    for (th, n) in theta.iter_mut().zip(&norms) {
        *th /= n;
    }
    let (lo, hi) = diag.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
        (lo.min(*v), hi.max(*v))
    });
    Some((theta, (lo / hi).powi(2)))
}

/// θ of structure (na, nb, nk) in regression form: y(t) = Σ θᵢ y(t − i) +
/// Σ θ_{na+j} u(t − nk − j) (+ c + c′ t if fitted, t on the experiment's
/// clock), i.e. θᵢ = −aᵢ.
fn regression(
    d: Data<'_>,
    t: usize,
    (na, nb, nk): (usize, usize, usize),
    theta: &[f64],
    past: &[f64],
) -> f64 {
    let mut v = 0.0;
    for i in 1..=na {
        v += theta[i - 1] * past[t - i];
    }
    for j in 0..nb {
        v += theta[na + j] * d.u[t - nk - j];
    }
    if let Some(c) = theta.get(na + nb) {
        v += c;
    }
    if let Some(slope) = theta.get(na + nb + 1) {
        v += slope * (d.origin + t) as f64;
    }
    v
}

/// Simulation of the structure on `d` from measured initial conditions
/// (y before `t0`), over `t0..end`: (simulation RMS, fit %), or `None` if
/// it diverged.
fn simulate(
    d: Data<'_>,
    (na, nb, nk): (usize, usize, usize),
    theta: &[f64],
    t0: usize,
    end: usize,
) -> Option<(f64, f64)> {
    let mut yhat = d.y[..end].to_vec();
    let range =
        d.y.iter()
            .fold(0.0f64, |m, v| m.max(v.abs()))
            .max(f64::MIN_POSITIVE);
    let mean = d.y[t0..end].iter().sum::<f64>() / (end - t0) as f64;
    let (mut err, mut dev) = (0.0, 0.0);
    for t in t0..end {
        let v = regression(d, t, (na, nb, nk), theta, &yhat);
        if !(v.abs() <= 1e6 * range) {
            return None;
        }
        yhat[t] = v;
        err += (d.y[t] - v) * (d.y[t] - v);
        dev += (d.y[t] - mean) * (d.y[t] - mean);
    }
    let rms = (err / (end - t0) as f64).sqrt();
    let fit = if dev > 0.0 {
        100.0 * (1.0 - (err / dev).sqrt())
    } else {
        f64::NEG_INFINITY
    };
    Some((rms, fit))
}

fn check(cfg: &StructureConfig, d: Data<'_>, what: &str) -> Result<usize> {
    let g = cfg.grid;
    for (name, (lo, hi)) in [("na", g.na), ("nb", g.nb), ("nk", g.nk)] {
        if lo > hi {
            return Err(Error::invalid(
                name,
                format!("{lo}..{hi}"),
                "an empty or inverted range",
            ));
        }
    }
    if cfg.max_simulation == 0 {
        return Err(Error::invalid("max_simulation", 0, "must be ≥ 1"));
    }
    for (name, hi, max) in [
        (
            "delay_model.na",
            cfg.delay_model.0,
            crate::estimate::rls::MAX_ORDER,
        ),
        (
            "delay_model.nb",
            cfg.delay_model.1,
            crate::estimate::rls::MAX_ORDER,
        ),
        ("na", g.na.1, crate::estimate::rls::MAX_ORDER),
        ("nb", g.nb.1, crate::estimate::rls::MAX_ORDER),
        ("nk", g.nk.1, crate::study::order_study::MAX_DELAY + 1),
    ] {
        if hi > max {
            return Err(Error::invalid(name, hi, format!("must be ≤ {max}")));
        }
    }
    if g.nb.0 == 0 {
        return Err(Error::invalid(
            "nb",
            format!("{}..{}", g.nb.0, g.nb.1),
            "needs nb ≥ 1",
        ));
    }
    if d.u.len() != d.y.len() {
        return Err(Error::invalid(what, d.u.len(), "u and y differ in length"));
    }
    if d.origin
        .checked_add(d.y.len())
        .is_none_or(|end| end > 1 << 53)
    {
        return Err(Error::invalid(
            what,
            d.origin,
            "its origin and length must count samples below 2⁵³",
        ));
    }
    if let Some(k) = (0..d.y.len()).find(|&k| !(d.y[k].is_finite() && d.u[k].is_finite())) {
        return Err(Error::invalid(
            what,
            format!("sample {}", d.origin.saturating_add(k)),
            "holds a non-finite value",
        ));
    }
    let (.., t0) = first_sample(cfg);
    let d_max = g.na.1 + g.nb.1;
    if d.y.len() < t0 + 2 * d_max + 2 {
        return Err(Error::invalid(
            what,
            d.y.len(),
            format!(
                "too short for the grid: the largest lag is {t0} and the largest structure has {d_max} parameters, so at least {} samples are needed",
                t0 + 2 * d_max + 2
            ),
        ));
    }
    if let Some(&first) = d.y.first() {
        if d.y.iter().all(|&v| v == first) {
            return Err(Error::invalid(
                what,
                first,
                "the output never changes: there is nothing to fit or to validate on",
            ));
        }
    }
    Ok(t0)
}

/// Runs the grid on `estimation`, validated on `validation` if given.
///
/// ```
/// use gpcmod::study::structure::{study, Data, Grid, StructureConfig};
/// // y(t) = 0.5 y(t−1) + u(t−2) + e(t): na = 1, nb = 1, nk = 2.
/// let mut state = 1u64;
/// let mut uniform = move || {
///     state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
///     (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
/// };
/// let u: Vec<f64> = (0..400).map(|_| uniform().signum()).collect();
/// let mut y = vec![0.0; 400];
/// for t in 2..400 { y[t] = 0.5 * y[t - 1] + u[t - 2] + 0.05 * uniform(); }
/// let grid = Grid { na: (1, 3), nb: (1, 3), nk: (0, 3), diagonal: false };
/// let cfg = StructureConfig { grid, ..Default::default() };
/// let est = Data { u: &u[..300], y: &y[..300], origin: 0 };
/// let val = Data { u: &u[300..], y: &y[300..], origin: 300 };
/// let r = study(est, Some(val), &cfg).unwrap();
/// let p = &r.structures[r.picks.parsimonious.unwrap()];
/// assert_eq!((p.na, p.nb, p.nk), (1, 1, 2));
/// assert_eq!(r.delay_estimate, 2);
/// ```
pub fn study(
    estimation: Data<'_>,
    validation: Option<Data<'_>>,
    cfg: &StructureConfig,
) -> Result<StructureStudy> {
    let t0 = check(cfg, estimation, "estimation data")?;
    if let Some(v) = validation {
        check(cfg, v, "validation data")?;
    }
    if !(cfg.tolerance >= 0.0 && cfg.tolerance.is_finite()) {
        return Err(Error::invalid(
            "tolerance",
            cfg.tolerance,
            "must be finite and ≥ 0 (%)",
        ));
    }
    if cfg.closed_loop && cfg.grid.nk.1 == 0 {
        return Err(Error::invalid(
            "delays",
            "0..0",
            "closed-loop data need a delay nk ≥ 1 in the grid: with nk = 0 a structure fits the controller's u(t) from y(t)",
        ));
    }
    let (na_cols, last_u_lag, _) = first_sample(cfg);
    let u_lags = (cfg.grid.nk.0, last_u_lag);
    let est = Products::new(estimation, na_cols, u_lags, t0);
    let val = validation.map(|v| Products::new(v, na_cols, u_lags, t0));
    let n = est.samples as f64;
    let g = cfg.grid;
    let mut structures = Vec::new();
    let mut thetas = Vec::new();
    let mut ill_conditioned = Vec::new();
    let mut solved_by_qr = 0;
    for na in g.na.0..=g.na.1 {
        for nb in g.nb.0..=g.nb.1 {
            if g.diagonal && na != nb {
                continue;
            }
            for nk in g.nk.0..=g.nk.1 {
                let cols = est.columns(na, nb, nk, cfg.offset_terms);
                let (gm, b, _) = est.normal_equations(&cols);
                let d = cols.len() as f64;
                let solved = cholesky_solve(gm, &b).or_else(|| {
                    let q = qr_solve(estimation, &est, (na, nb, nk), cfg.offset_terms, t0);
                    solved_by_qr += usize::from(q.is_some());
                    q
                });
                let Some((theta, rcond)) = solved else {
                    ill_conditioned.push(format!("({na}, {nb}, {nk})"));
                    continue;
                };
                let loss = est.residual_sum(&cols, &theta);
                let sigma2 = (loss / n).max(f64::MIN_POSITIVE);
                let validation = match (validation, &val) {
                    (Some(vd), Some(vp)) => {
                        let ssr = vp.residual_sum(&cols, &theta);
                        let one_step = (ssr / vp.samples as f64).sqrt();
                        let end = vd.y.len().min(t0.saturating_add(cfg.max_simulation));
                        let sim = simulate(vd, (na, nb, nk), &theta, t0, end);
                        Some(Validation {
                            one_step_rms: one_step,
                            one_step_fit: 100.0 * (1.0 - (ssr / vp.centred_sum()).sqrt()),
                            simulation_rms: sim.map(|s| s.0),
                            fit: sim.map(|s| s.1),
                            diverged: sim.is_none(),
                        })
                    }
                    _ => None,
                };
                let mut parameters: Vec<f64> = theta[..na].iter().map(|t| -t).collect();
                parameters.extend_from_slice(&theta[na..]);
                structures.push(StructureResult {
                    na,
                    nb,
                    nk,
                    loss,
                    aic: n * sigma2.ln() + 2.0 * d,
                    bic: n * sigma2.ln() + d * n.ln(),
                    fpe: sigma2 * (n + d) / (n - d),
                    rcond,
                    parameters,
                    validation,
                });
                thetas.push(theta);
            }
        }
    }
    if structures.is_empty() {
        return Err(Error::Numerical {
            context: "structure study",
            reason: "every structure's normal equations are singular (an input that does not excite the data?)".into(),
        });
    }
    let eligible = |s: &StructureResult| !(cfg.closed_loop && s.nk == 0);
    let argmin = |f: &dyn Fn(&StructureResult) -> f64| {
        (0..structures.len())
            .filter(|&i| eligible(&structures[i]) && f(&structures[i]).is_finite())
            .min_by(|&i, &j| f(&structures[i]).total_cmp(&f(&structures[j])))
    };
    let rms_of = |s: &StructureResult| s.validation.map_or(f64::NAN, |v| v.one_step_rms);
    let validation_one_step = argmin(&rms_of);
    let parsimonious = validation_one_step.and_then(|best| {
        let threshold = rms_of(&structures[best]) * (1.0 + cfg.tolerance / 100.0);
        let size = structures
            .iter()
            .filter(|s| eligible(s) && rms_of(s) <= threshold)
            .map(StructureResult::size)
            .min()?;
        argmin(&|s| match rms_of(s) {
            r if s.size() == size && r <= threshold => r,
            _ => f64::NAN,
        })
    });
    let picks = StructurePicks {
        aic: argmin(&|s| s.aic).unwrap_or(0),
        bic: argmin(&|s| s.bic).unwrap_or(0),
        fpe: argmin(&|s| s.fpe).unwrap_or(0),
        validation_one_step,
        validation_fit: argmin(&|s| s.validation.and_then(|v| v.fit).map_or(f64::NAN, |f| -f)),
        parsimonious,
    };
    let (dna, dnb) = cfg.delay_model;
    let delay_losses: Vec<(usize, f64)> = (g.nk.0..=g.nk.1)
        .filter(|&nk| !(cfg.closed_loop && nk == 0))
        .filter_map(|nk| {
            let cols = est.columns(dna, dnb, nk, cfg.offset_terms);
            let (gm, b, _) = est.normal_equations(&cols);
            cholesky_solve(gm, &b).map(|(th, _)| (nk, est.residual_sum(&cols, &th)))
        })
        .collect();
    let delay_estimate = delay_losses
        .iter()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(g.nk.0, |d| d.0);
    let tested = parsimonious.unwrap_or(picks.bic);
    let (data, label) = match validation {
        Some(v) => (v, "validation"),
        None => (estimation, "estimation"),
    };
    let residuals = residual_test(
        data,
        &structures[tested],
        &thetas[tested],
        t0,
        cfg.residual_lags,
        tested,
        label,
    );
    let pick_on_edge = {
        let t = &structures[tested];
        g.edges_of(t.na, t.nb, t.nk)
    };
    Ok(StructureStudy {
        grid: g,
        estimation_samples: est.samples,
        validation_samples: val.as_ref().map(|v| v.samples),
        simulation_samples: validation
            .map(|v| v.y.len().min(t0.saturating_add(cfg.max_simulation)) - t0),
        structures,
        ill_conditioned,
        solved_by_qr,
        picks,
        tolerance: cfg.tolerance,
        delay_estimate,
        delay_losses,
        residuals,
        pick_on_edge,
        feedthrough_left_out: cfg.closed_loop && g.nk.0 == 0,
    })
}

/// The one-step residuals of `s` on `d` and their correlation tests.
fn residual_test(
    d: Data<'_>,
    s: &StructureResult,
    theta: &[f64],
    t0: usize,
    lags: usize,
    index: usize,
    label: &'static str,
) -> ResidualTest {
    let e: Vec<f64> = (t0..d.y.len())
        .map(|t| d.y[t] - regression(d, t, (s.na, s.nb, s.nk), theta, d.y))
        .collect();
    let u = &d.u[t0..];
    let n = e.len();
    let lags = lags.min(n.saturating_sub(1));
    let ree0: f64 = e.iter().map(|x| x * x).sum();
    let ruu0: f64 = u.iter().map(|x| x * x).sum();
    let norm = |v: f64, z: f64| if z > 0.0 { v / z } else { 0.0 };
    let autocorrelation: Vec<f64> = (1..=lags)
        .map(|tau| norm((tau..n).map(|t| e[t] * e[t - tau]).sum(), ree0))
        .collect();
    let cross_norm = (ree0 * ruu0).sqrt();
    let cross_correlation: Vec<f64> = (-(lags as isize)..=lags as isize)
        .map(|tau| {
            // r_ue(τ) = Σ e(t) u(t − τ)
            let sum: f64 = (0..n as isize)
                .filter(|t| (0..n as isize).contains(&(t - tau)))
                .map(|t| e[t as usize] * u[(t - tau) as usize])
                .sum();
            norm(sum, cross_norm)
        })
        .collect();
    let bound = 2.576 / (n as f64).sqrt();
    let beyond = |v: &[f64]| v.iter().filter(|r| r.abs() > bound).count();
    ResidualTest {
        structure: index,
        data: label,
        samples: n,
        bound,
        autocorrelation_beyond: beyond(&autocorrelation),
        cross_correlation_beyond: beyond(&cross_correlation),
        autocorrelation,
        cross_correlation,
    }
}
