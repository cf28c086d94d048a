//! The Diophantine identity of GPC (thesis eq. 2.8) and the predictor
//! polynomials it yields (eqs 2.9, 2.10), by the standard recursion over the
//! prediction horizon j.
//!
//! ```text
//! 1 = E_j(q⁻¹) Ã(q⁻¹) + q⁻ʲ F_j(q⁻¹),   Ã = A Δ,  Δ = 1 − q⁻¹,  deg E_j = j − 1,  deg F_j = n_a
//! G_j = E_j B = g₀ + g₁q⁻¹ + … + g_{j−1}q^{−(j−1)} + q⁻ʲ H_j(q⁻¹)
//! ŷ(t+j) = F_j y(t) + G_j Δu(t+j−1)
//!        = Σ_{i<j} g_i Δu(t+j−1−i)  +  [F_j y(t) + H_j Δu(t−1)]   (forced + free response f_j)
//! ```
//!
//! Recursion (j → j+1), with e_j = F_j(0):
//! F_{j+1}(i) = F_j(i+1) − ã_{i+1} e_j; g_j = H_j(0) + e_j b₀;
//! H_{j+1}(m) = H_j(m+1) + e_j b_{m+1}. Each step costs O(n_a + n_b); the g_j
//! are the step-response coefficients of B/A.

/// Ã = A·Δ as `[1, ã₁, …, ã_{na+1}]` from A's `[a₁, …, a_na]`, written into `out`
/// (length na + 2).
///
/// # Panics
///
/// If `out` is shorter than na + 2 (debug builds: of another length).
pub fn a_tilde(a: &[f64], out: &mut [f64]) {
    let na = a.len();
    debug_assert_eq!(out.len(), na + 2);
    let coef = |i: usize| {
        if i == 0 {
            1.0
        } else if i <= na {
            a[i - 1]
        } else {
            0.0
        }
    };
    for (i, o) in out.iter_mut().enumerate() {
        *o = coef(i) - if i > 0 { coef(i - 1) } else { 0.0 };
    }
}

/// Walks the Diophantine recursion for j = 1, 2, … and hands each step to a
/// visitor, without allocating: the caller owns the buffers.
///
/// `at` = Ã (length na + 2), `b` = B as `[b₀, …, b_{nb−1}]` (the thesis's
/// b₁…b_n acting on u(t−1)…), `f` (length na + 1) and `h` (length
/// max(nb − 1, 0)) are scratch. For each j = 1..=`n2` the visitor gets
/// (j, g_{j−1}, F_j, H_j).
///
/// # Panics
///
/// If `at` is empty or a buffer has another length than stated (the
/// allocation-free hot path of [`crate::control::gpc`], which sizes them).
///
/// ```
/// use gpcmod::control::diophantine::{a_tilde, recurse};
/// // A = 1 − 0.8q⁻¹, B = 0.4: step response 0.4, 0.72, 0.976, 1.1808; F₄ = [3.3616, −2.3616].
/// let mut at = [0.0; 3];
/// a_tilde(&[-0.8], &mut at);
/// let (mut f, mut h) = ([0.0; 2], [0.0; 0]);
/// let mut g = vec![];
/// let mut f4 = [0.0; 2];
/// recurse(&at, &[0.4], 4, &mut f, &mut h, |j, gj, fj, _| {
///     g.push(gj);
///     if j == 4 { f4.copy_from_slice(fj); }
/// });
/// assert!((g[3] - 1.1808).abs() < 1e-12 && (f4[0] - 3.3616).abs() < 1e-12);
/// ```
pub fn recurse(
    at: &[f64],
    b: &[f64],
    n2: usize,
    f: &mut [f64],
    h: &mut [f64],
    mut visit: impl FnMut(usize, f64, &[f64], &[f64]),
) {
    let na1 = at.len() - 1; // na + 1 = length of F
    debug_assert_eq!(f.len(), na1);
    let nh = b.len().saturating_sub(1);
    debug_assert_eq!(h.len(), nh);
    for i in 0..na1 {
        f[i] = -at[i + 1];
    }
    h.copy_from_slice(&b[1..=nh]);
    let mut g = b.first().copied().unwrap_or(0.0);
    for j in 1..=n2 {
        visit(j, g, f, h);
        if j == n2 {
            break;
        }
        let e = f[0];
        g = h.first().copied().unwrap_or(0.0) + e * b.first().copied().unwrap_or(0.0);
        for i in 0..na1 {
            let next = if i + 1 < na1 { f[i + 1] } else { 0.0 };
            f[i] = next - at[i + 1] * e;
        }
        for m in 0..nh {
            let next = if m + 1 < nh { h[m + 1] } else { 0.0 };
            h[m] = next + e * b[m + 1];
        }
    }
}
