//! Closed-loop poles of the GPC loop (thesis 5.3, after Clarke et al. and
//! Latornell): the GPC law in RST form and the roots of the closed-loop
//! characteristic polynomial.
//!
//! With k the first row of (GᵀG + λI)⁻¹Gᵀ over j = N1..N2, the GPC law
//! Δu(t) = Σ k_j (w(t+j) − F_j y(t) − H_j Δu(t−1)) reads
//!
//! ```text
//! R(q⁻¹) Δu(t) = Σ k_j w(t+j) − S(q⁻¹) y(t),  R = 1 + q⁻¹ Σ k_j H_j,  S = Σ k_j F_j
//! ```
//!
//! and on a plant A_p y = B_p u(t−1) the loop's characteristic polynomial is
//! P_cl = A_p Δ R + q⁻¹ B_p S. With the estimated model as the plant, P_cl
//! has the na + 1 GPC poles plus roots at the origin (C = 1).

use crate::control::diophantine::{a_tilde, recurse};
use crate::control::gpc::GpcConfig;
use crate::error::{Error, Result};
use faer::linalg::solvers::Solve;
use faer::{c64, Mat};
use serde::Serialize;

/// The GPC law in RST form.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rst {
    /// R(q⁻¹) = [1, r₁, …] acting on Δu(t).
    pub r: Vec<f64>,
    /// S(q⁻¹) = [s₀, s₁, …] acting on y(t).
    pub s: Vec<f64>,
    /// Weights k_j of w(t+j), j = N1..N2 (their sum is S(1): no offset).
    pub k: Vec<f64>,
}

/// The RST form of GPC for the model a = [a₁…], b = [b₁…].
pub fn gpc_rst(a: &[f64], b: &[f64], cfg: &GpcConfig) -> Result<Rst> {
    cfg.validate()?;
    if let Some(v) = a.iter().chain(b).find(|v| !v.is_finite()) {
        return Err(Error::NonFiniteInput {
            name: "model coefficient",
            value: *v,
        });
    }
    if b.is_empty() {
        return Err(Error::invalid(
            "b",
            0,
            "the model needs at least one b coefficient",
        ));
    }
    let (na, nb) = (a.len(), b.len());
    let mut at = vec![0.0; na + 2];
    a_tilde(a, &mut at);
    let (mut f, mut h) = (vec![0.0; na + 1], vec![0.0; nb - 1]);
    let mut g = vec![0.0; cfg.n2];
    let mut fs = Vec::with_capacity(cfg.n2);
    let mut hs = Vec::with_capacity(cfg.n2);
    recurse(&at, b, cfg.n2, &mut f, &mut h, |j, gj, fj, hj| {
        g[j - 1] = gj;
        fs.push(fj.to_vec());
        hs.push(hj.to_vec());
    });
    let rows: Vec<usize> = (cfg.n1..=cfg.n2).collect();
    let gm = Mat::from_fn(rows.len(), cfg.nu, |i, p| {
        if rows[i] > p {
            g[rows[i] - 1 - p]
        } else {
            0.0
        }
    });
    let m = Mat::from_fn(cfg.nu, cfg.nu, |p, q| {
        (0..rows.len())
            .map(|i| gm[(i, p)] * gm[(i, q)])
            .sum::<f64>()
            + if p == q { cfg.lambda } else { 0.0 }
    });
    let e1 = Mat::from_fn(cfg.nu, 1, |i, _| if i == 0 { 1.0 } else { 0.0 });
    let z = m.partial_piv_lu().solve(&e1);
    let k: Vec<f64> = (0..rows.len())
        .map(|i| (0..cfg.nu).map(|p| z[(p, 0)] * gm[(i, p)]).sum())
        .collect();
    if k.iter().any(|v| !v.is_finite()) {
        return Err(Error::Numerical {
            context: "gpc_rst",
            reason: "GᵀG + λI is singular".into(),
        });
    }
    let mut r = vec![0.0; nb];
    r[0] = 1.0;
    let mut s = vec![0.0; na + 1];
    for (i, &j) in rows.iter().enumerate() {
        for (m, hm) in hs[j - 1].iter().enumerate() {
            r[m + 1] += k[i] * hm;
        }
        for (m, fm) in fs[j - 1].iter().enumerate() {
            s[m] += k[i] * fm;
        }
    }
    Ok(Rst { r, s, k })
}

/// Product of two polynomials in q⁻¹.
pub fn poly_mul(p: &[f64], q: &[f64]) -> Vec<f64> {
    if p.is_empty() || q.is_empty() {
        return vec![];
    }
    let mut out = vec![0.0; p.len() + q.len() - 1];
    for (i, a) in p.iter().enumerate() {
        for (j, b) in q.iter().enumerate() {
            out[i + j] += a * b;
        }
    }
    out
}

/// P_cl = A_p Δ R + q⁻¹ B_p S for the plant a_p = [a₁…], b_p = [b₁…].
pub fn closed_loop_polynomial(a_plant: &[f64], b_plant: &[f64], rst: &Rst) -> Vec<f64> {
    let mut at = vec![0.0; a_plant.len() + 2];
    a_tilde(a_plant, &mut at);
    let left = poly_mul(&at, &rst.r);
    let right = poly_mul(b_plant, &rst.s);
    let n = left.len().max(right.len() + 1);
    (0..n)
        .map(|i| {
            left.get(i).copied().unwrap_or(0.0)
                + if i >= 1 {
                    right.get(i - 1).copied().unwrap_or(0.0)
                } else {
                    0.0
                }
        })
        .collect()
}

/// Roots in z of p(q⁻¹) = p₀ + p₁q⁻¹ + … + p_n q⁻ⁿ (p₀ ≠ 0), i.e. of
/// p₀zⁿ + … + p_n, from the eigenvalues of the companion matrix. Trailing
/// zero coefficients (roots at the origin) are dropped first.
pub fn roots(p: &[f64]) -> Result<Vec<c64>> {
    if p.is_empty() {
        return Err(Error::invalid("polynomial", "[]", "has no coefficients"));
    }
    if let Some(v) = p.iter().find(|v| !v.is_finite()) {
        return Err(Error::NonFiniteInput {
            name: "polynomial coefficient",
            value: *v,
        });
    }
    let scale = p.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let last = p.iter().rposition(|v| v.abs() > 1e-14 * scale).unwrap_or(0);
    let p = &p[..=last];
    if p.is_empty() || p[0] == 0.0 {
        return Err(Error::invalid(
            "polynomial",
            "p₀ = 0",
            "leading coefficient must be non-zero",
        ));
    }
    let n = p.len() - 1;
    if n == 0 {
        return Ok(vec![]);
    }
    let comp = Mat::from_fn(n, n, |i, j| {
        if i == 0 {
            -p[j + 1] / p[0]
        } else if j + 1 == i {
            1.0
        } else {
            0.0
        }
    });
    comp.eigenvalues().map_err(|e| Error::Numerical {
        context: "roots",
        reason: format!("{e:?}"),
    })
}

/// A closed-loop pole with its modulus.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pole {
    /// Real part.
    pub re: f64,
    /// Imaginary part.
    pub im: f64,
    /// |z|; > 1 is unstable.
    pub modulus: f64,
}

/// Closed-loop poles of GPC (designed on the model a, b) acting on the plant
/// a_p, b_p, sorted by decreasing modulus. Pass the model as the plant for the
/// nominal poles.
pub fn closed_loop_poles(
    a: &[f64],
    b: &[f64],
    cfg: &GpcConfig,
    a_plant: &[f64],
    b_plant: &[f64],
) -> Result<Vec<Pole>> {
    let rst = gpc_rst(a, b, cfg)?;
    let mut poles: Vec<Pole> = roots(&closed_loop_polynomial(a_plant, b_plant, &rst))?
        .into_iter()
        .map(|z| Pole {
            re: z.re,
            im: z.im,
            modulus: z.norm(),
        })
        .collect();
    poles.sort_by(|x, y| y.modulus.total_cmp(&x.modulus));
    Ok(poles)
}

/// A pole of B/A with the zero nearest to it, where that zero is closer than
/// the tolerance: the pair nearly cancels, so the mode hardly shows between
/// u and y.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NearCancellation {
    /// The pole.
    pub pole: Pole,
    /// The zero paired with it.
    pub zero: Pole,
    /// |pole − zero|.
    pub distance: f64,
}

/// The pole–zero pairs of B(q⁻¹)/A(q⁻¹) closer than `tolerance` in the z
/// plane, each zero used once (nearest pairs first). `a` = [1, a₁, …],
/// `b` = [b₁, …] as in [`Arx`](crate::discrete::Arx).
///
/// The input–output order of the model is A's degree less the number of
/// pairs returned: the order an estimator needs to reproduce u → y to within
/// the residue of the cancelled modes.
///
/// ```
/// // (1 − 0.5q⁻¹)(1 − 0.9q⁻¹) over q⁻¹(1 − 0.501q⁻¹): the pole at 0.5 nearly cancels.
/// let a = [1.0, -1.4, 0.45];
/// let b = [1.0, -0.501];
/// let pairs = gpcmod::control::poles::near_cancellations(&a, &b, 0.01).unwrap();
/// assert_eq!(pairs.len(), 1);
/// assert!((pairs[0].pole.re - 0.5).abs() < 1e-9 && (pairs[0].distance - 0.001).abs() < 1e-9);
/// ```
pub fn near_cancellations(a: &[f64], b: &[f64], tolerance: f64) -> Result<Vec<NearCancellation>> {
    let as_pole = |z: c64| Pole {
        re: z.re,
        im: z.im,
        modulus: z.norm(),
    };
    let poles = roots(a)?;
    let first = b.iter().position(|v| *v != 0.0).unwrap_or(b.len());
    let zeros = if first < b.len() {
        roots(&b[first..])?
    } else {
        vec![]
    };
    let mut candidates: Vec<(f64, usize, usize)> = poles
        .iter()
        .enumerate()
        .flat_map(|(i, p)| {
            zeros
                .iter()
                .enumerate()
                .map(move |(j, z)| ((p - z).norm(), i, j))
        })
        .filter(|(d, _, _)| *d < tolerance)
        .collect();
    candidates.sort_by(|x, y| x.0.total_cmp(&y.0));
    let (mut pole_used, mut zero_used) = (vec![false; poles.len()], vec![false; zeros.len()]);
    let mut pairs = vec![];
    for (d, i, j) in candidates {
        if !pole_used[i] && !zero_used[j] {
            pole_used[i] = true;
            zero_used[j] = true;
            pairs.push(NearCancellation {
                pole: as_pole(poles[i]),
                zero: as_pole(zeros[j]),
                distance: d,
            });
        }
    }
    Ok(pairs)
}
