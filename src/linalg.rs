//! Small dense solves the algorithms share, in place and without
//! allocation (GPC's law runs one every sample).

/// Solves M x = r for a symmetric positive definite M (n × n, row-major)
/// by Cholesky, in place: M's lower triangle becomes the factor L (LLᵀ =
/// M) and r becomes x. A pivot at or below `min_pivot_ratio` × the largest
/// diagonal entry of M (or a zero M) stops the solve and is returned as
/// `Err(pivot)`, with M and r part-way.
///
/// ```
/// use gpcmod::linalg::cholesky_solve;
/// let mut m = [4.0, 2.0, 2.0, 3.0];
/// let mut r = [2.0, 1.0];
/// cholesky_solve(&mut m, &mut r, 2, 1e-14).unwrap();
/// assert!((r[0] - 0.5).abs() < 1e-15 && r[1].abs() < 1e-15);
/// ```
pub fn cholesky_solve(
    m: &mut [f64],
    r: &mut [f64],
    n: usize,
    min_pivot_ratio: f64,
) -> Result<(), f64> {
    let max_diag = (0..n).fold(0.0f64, |acc, i| acc.max(m[i * n + i].abs()));
    for j in 0..n {
        let mut d = m[j * n + j];
        for k in 0..j {
            d -= m[j * n + k] * m[j * n + k];
        }
        if !(d > min_pivot_ratio * max_diag) || max_diag == 0.0 {
            return Err(d);
        }
        let d = d.sqrt();
        m[j * n + j] = d;
        for i in j + 1..n {
            let mut s = m[i * n + j];
            for k in 0..j {
                s -= m[i * n + k] * m[j * n + k];
            }
            m[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = r[i];
        for k in 0..i {
            s -= m[i * n + k] * r[k];
        }
        r[i] = s / m[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = r[i];
        for k in i + 1..n {
            s -= m[k * n + i] * r[k];
        }
        r[i] = s / m[i * n + i];
    }
    Ok(())
}
