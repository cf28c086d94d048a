//! Matrix exponential by scaling and squaring with a degree-13 Padé
//! approximant (Higham, *SIAM J. Matrix Anal. Appl.* 26(4), 2005).
//!
//! The thesis (eq. 3.17) expands `∫ exp(As) ds` in a truncated series; for
//! the stiff, lightly damped flexible link that loses digits quickly, so the
//! crate uses the backward-stable Padé method instead (relative error
//! ~1e-15 for well-conditioned problems).

use crate::error::{Error, Result};
use faer::linalg::solvers::Solve;
use faer::Mat;

/// Padé(13) numerator coefficients b₀..b₁₃.
const PADE13: [f64; 14] = [
    64_764_752_532_480_000.0,
    32_382_376_266_240_000.0,
    7_771_770_303_897_600.0,
    1_187_353_796_428_800.0,
    129_060_195_264_000.0,
    10_559_470_521_600.0,
    670_442_572_800.0,
    33_522_128_640.0,
    1_323_241_920.0,
    40_840_800.0,
    960_960.0,
    16_380.0,
    182.0,
    1.0,
];

/// Largest 1-norm for which Padé(13) without scaling meets unit round-off.
const THETA13: f64 = 5.371_920_351_148_152;

/// Matrix 1-norm (largest absolute column sum).
pub fn norm1(a: &Mat<f64>) -> f64 {
    (0..a.ncols())
        .map(|j| (0..a.nrows()).map(|i| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// `Σ cᵢ Mᵢ` for matrices of equal shape.
fn lincomb(terms: &[(f64, &Mat<f64>)]) -> Mat<f64> {
    let (r, c) = (terms[0].1.nrows(), terms[0].1.ncols());
    Mat::from_fn(r, c, |i, j| terms.iter().map(|(k, m)| k * m[(i, j)]).sum())
}

/// Diagonal balancing (Parlett & Reinsch, as LAPACK's `dgebal` without
/// permutations): returns B = D⁻¹ A D and d = diag(D), with d powers of two
/// so that the scaling is exact. Physical models mix units (β/V ~ 1e11 next
/// to D_m/J ~ 1e-5): unbalanced, the squarings multiply the rounding errors
/// of the big entries into the small ones.
fn balance(a: &Mat<f64>) -> (Mat<f64>, Vec<f64>) {
    let n = a.nrows();
    let mut b = a.clone();
    let mut d = vec![1.0; n];
    for _sweep in 0..100 {
        let mut converged = true;
        for i in 0..n {
            let c: f64 = (0..n).filter(|&j| j != i).map(|j| b[(j, i)].abs()).sum();
            let r: f64 = (0..n).filter(|&j| j != i).map(|j| b[(i, j)].abs()).sum();
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let total = c + r;
            let (mut f, mut cc) = (1.0, c);
            while cc < r / 2.0 {
                f *= 2.0;
                cc *= 4.0;
            }
            while cc >= r * 2.0 {
                f /= 2.0;
                cc /= 4.0;
            }
            if (cc + r) / f < 0.95 * total {
                converged = false;
                d[i] *= f;
                for j in 0..n {
                    b[(i, j)] /= f;
                    b[(j, i)] *= f;
                }
            }
        }
        if converged {
            break;
        }
    }
    (b, d)
}

/// `exp(A)` for a square matrix `A`, balanced first.
///
/// ```
/// use faer::Mat;
/// let a = Mat::from_fn(2, 2, |i, j| [[0.0, 1.0], [-1.0, 0.0]][i][j]);
/// let e = gpcmod::discrete::expm(&a).unwrap();
/// assert!((e[(0, 0)] - 1f64.cos()).abs() < 1e-15);
/// assert!((e[(0, 1)] - 1f64.sin()).abs() < 1e-15);
/// ```
pub fn expm(a: &Mat<f64>) -> Result<Mat<f64>> {
    let n = a.nrows();
    if n != a.ncols() {
        return Err(Error::Numerical {
            context: "expm",
            reason: format!("matrix is {}x{}, not square", n, a.ncols()),
        });
    }
    if a.col_iter().any(|c| c.iter().any(|v| !v.is_finite())) {
        return Err(Error::Numerical {
            context: "expm",
            reason: "matrix has non-finite entries".into(),
        });
    }
    let (a, d) = balance(a);
    let a = &a;
    let norm = norm1(a);
    let squarings = if norm > THETA13 {
        (norm / THETA13).log2().ceil() as i32
    } else {
        0
    };
    let scale = 0.5f64.powi(squarings);
    let a = lincomb(&[(scale, a)]);
    let b = &PADE13;
    let id = Mat::<f64>::identity(n, n);
    let a2 = &a * &a;
    let a4 = &a2 * &a2;
    let a6 = &a4 * &a2;
    let u_inner = &a6 * lincomb(&[(b[13], &a6), (b[11], &a4), (b[9], &a2)]);
    let u_inner = lincomb(&[
        (1.0, &u_inner),
        (b[7], &a6),
        (b[5], &a4),
        (b[3], &a2),
        (b[1], &id),
    ]);
    let u = &a * &u_inner;
    let v_inner = &a6 * lincomb(&[(b[12], &a6), (b[10], &a4), (b[8], &a2)]);
    let v = lincomb(&[
        (1.0, &v_inner),
        (b[6], &a6),
        (b[4], &a4),
        (b[2], &a2),
        (b[0], &id),
    ]);
    let p = lincomb(&[(1.0, &v), (1.0, &u)]);
    let q = lincomb(&[(1.0, &v), (-1.0, &u)]);
    let mut r = q.partial_piv_lu().solve(&p);
    for _ in 0..squarings {
        r = &r * &r;
    }
    let r = Mat::from_fn(n, n, |i, j| r[(i, j)] * d[i] / d[j]);
    if r.col_iter().any(|c| c.iter().any(|v| !v.is_finite())) {
        return Err(Error::Numerical {
            context: "expm",
            reason: format!("result is not finite (1-norm of input {norm:e})"),
        });
    }
    Ok(r)
}
