//! How sensitive are the thesis's printed flexible-link models (eqs
//! 3.21–3.23) to the rounding of Table B.1? Prints, for 2, 3 and 4 modes:
//! the deviation of the model built from the printed values; the smallest
//! deviation found by a coordinate search inside the rounding box of every
//! printed cell; and the best deviation over a free total inertia I_T.
//! The findings are recorded in docs/thesis-errata.md.
//!
//! Run: `cargo run --release --example thesis_sensitivity`

use gpcmod::plant::flexible_link::{FlexibleLinkModel, ModalParameters};

fn printed(n: usize) -> (Vec<f64>, Vec<f64>) {
    match n {
        2 => (
            vec![1.5506, -0.4874, 0.5763, -1.2837, 1.0311, -0.3870],
            vec![0.0534, 0.4899, 0.1043, -0.1471, 0.1764, 0.0187],
        ),
        3 => (
            vec![
                0.0662, 2.0013, 0.6734, -1.7043, -1.1544, 0.9074, 0.6223, -0.4120,
            ],
            vec![
                0.0576, 0.5583, 0.8196, -0.1301, -0.6113, 0.0127, 0.1971, 0.0217,
            ],
        ),
        _ => (
            vec![
                1.1390, 1.2433, -1.3167, -1.1016, 0.9544, 0.8454, -1.0645, -0.3661, 0.8878, -0.3062,
            ],
            vec![
                0.0583, 0.4965, 0.2602, -0.6346, 0.0219, 0.4743, -0.2846, -0.1749, 0.1224, 0.0172,
            ],
        ),
    }
}

/// Largest deviation from the printed model (a₄ of eq. 3.23 excluded: misprint).
fn deviation(x: &[f64], n: usize) -> f64 {
    let p = ModalParameters {
        total_inertia: x[0],
        i1: x[1..1 + n].to_vec(),
        i2: x[1 + n..1 + 2 * n].to_vec(),
        i3: x[1 + 2 * n..].to_vec(),
    };
    if p.residual_hub_inertia() <= 0.0 {
        return f64::MAX;
    }
    let Ok(arx) = FlexibleLinkModel::new(p, 0.05).and_then(|m| m.arx(0.01)) else {
        return f64::MAX;
    };
    let (pa, pb) = printed(n);
    let da = (1..=n * 2 + 2)
        .filter(|&i| !(n == 4 && i == 4))
        .map(|i| (-arx.a[i] - pa[i - 1]).abs())
        .fold(0.0, f64::max);
    let db = arx
        .b
        .iter()
        .zip(&pb)
        .map(|(b, p)| (b * 1e3 - p).abs())
        .fold(0.0, f64::max);
    da.max(db)
}

fn main() {
    let i1 = [0.2404, -0.03835, 0.00138, -0.00699];
    let i1_half = [0.5e-4, 0.5e-5, 0.5e-5, 0.5e-5];
    // Mode 3's I2 and I3 are blank in Table B.1: filled with 0.2113 and ω₃²·0.2113.
    let i3 = [1774.4, 69681.4, 1606.0 * 1606.0 * 0.2113, 2_097_707.0];
    let i3_half = [0.05, 0.05, 500.0, 0.5];
    for n in [2usize, 3, 4] {
        let mut center = vec![0.2817];
        center.extend(&i1[..n]);
        center.extend(vec![0.2113; n]);
        center.extend(&i3[..n]);
        let mut half = vec![0.5e-4];
        half.extend(&i1_half[..n]);
        half.extend(vec![0.5e-4; n]);
        half.extend(&i3_half[..n]);
        let start = deviation(&center, n);
        let (mut x, mut best) = (center.clone(), start);
        let mut step: Vec<f64> = half.iter().map(|h| h / 2.0).collect();
        for _ in 0..400 {
            for k in 0..x.len() {
                for s in [-1.0, 1.0] {
                    let mut y = x.clone();
                    y[k] = (y[k] + s * step[k]).clamp(center[k] - half[k], center[k] + half[k]);
                    let d = deviation(&y, n);
                    if d < best {
                        best = d;
                        x = y;
                    }
                }
            }
            step.iter_mut().for_each(|s| *s *= 0.97);
        }
        let (free_best, free_it) = (0..4000)
            .map(|k| {
                let mut y = center.clone();
                y[0] = 0.2815 + k as f64 * 1e-7;
                (deviation(&y, n), y[0])
            })
            .fold((f64::MAX, 0.0), |a, b| if b.0 < a.0 { b } else { a });
        println!("{n} modes: printed values {start:.2e}; best inside the rounding box {best:.2e}; best free I_T {free_best:.2e} at I_T = {free_it:.4}");
        println!("  box point: {x:?}");
    }
}
