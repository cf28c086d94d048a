//! Batch least squares of ARX models (src/least_squares.rs) on data whose
//! loss is known exactly.

use approx::assert_relative_eq;
use gpcmod::estimate::least_squares::{arx_loss, arx_loss_extended};

/// y(t) = 1.5 y(t−1) − 0.7 y(t−2) + u(t−1) + 0.5 u(t−2), driven by a
/// deterministic rich input; newest first.
fn second_order(len: usize) -> (Vec<f64>, Vec<f64>) {
    let u: Vec<f64> = (0..len)
        .map(|k| ((k * 7919 % 13) as f64 - 6.0) / 6.0)
        .collect();
    let mut y = vec![0.0; len];
    for t in 2..len {
        y[t] = 1.5 * y[t - 1] - 0.7 * y[t - 2] + u[t - 1] + 0.5 * u[t - 2];
    }
    (y.into_iter().rev().collect(), u.into_iter().rev().collect())
}

#[test]
fn the_true_order_leaves_no_loss_and_a_lower_one_does() {
    let (y, u) = second_order(200);
    let exact = arx_loss(&y, &u, 2, 100).unwrap();
    assert_eq!((exact.order, exact.samples), (2, 100));
    assert!(exact.loss < 1e-20, "{}", exact.loss);
    let under = arx_loss(&y, &u, 1, 100).unwrap();
    assert!(under.loss > 1.0, "{}", under.loss);
}

#[test]
fn an_over_parametrised_model_fits_exactly_though_the_data_cannot_fix_it() {
    // Order 4 of an order-2 system: a common factor of degree 2 leaves two
    // directions of θ the data cannot fix, and the loss is still the least.
    let (y, u) = second_order(200);
    let over = arx_loss(&y, &u, 4, 100).unwrap();
    assert!(over.loss < 1e-20, "{}", over.loss);
    // With noise on y, a larger model fits it a little better, never worse.
    let noisy: Vec<f64> = y
        .iter()
        .enumerate()
        .map(|(k, v)| v + 1e-3 * (((k * 7907) % 17) as f64 - 8.0) / 8.0)
        .collect();
    let v2 = arx_loss(&noisy, &u, 2, 100).unwrap().loss;
    let v4 = arx_loss(&noisy, &u, 4, 100).unwrap().loss;
    assert!(v4 <= v2 && v4 > 0.5 * v2, "V2 {v2} V4 {v4}");
}

#[test]
fn the_loss_is_the_residual_of_a_hand_checkable_fit() {
    // y(t) = y(t−1) + 1 with u ≡ 0 has no ARX(1) fit but y = a·y(t−1);
    // over rows y = 2, 3, 4 from 1, 2, 3: a = 20/14, loss = 29 − 400/14.
    let y = [4.0, 3.0, 2.0, 1.0];
    let u = [0.0; 4];
    let fit = arx_loss(&y, &u, 1, 3).unwrap();
    assert_eq!(fit.samples, 3);
    assert_relative_eq!(fit.loss, 29.0 - 400.0 / 14.0, max_relative = 1e-12);
}

#[test]
fn too_few_rows_or_a_non_finite_sample_is_an_error() {
    let (y, u) = second_order(10);
    let e = arx_loss(&y, &u, 4, 100).unwrap_err();
    assert!(e.to_string().contains("least_squares.window"), "{e}");
    let mut bad = y.clone();
    bad[3] = f64::NAN;
    assert!(arx_loss(&bad, &u, 1, 5).is_err());
}

#[test]
fn an_extended_b_fits_an_untold_sample_of_dead_time_exactly() {
    // The inputs logged one sample before they act (newest first, so one
    // sample later in the vector): `second_order`'s plant behind one more
    // sample of dead time.
    let (y, u) = second_order(201);
    let late: Vec<f64> = std::iter::once(0.0).chain(u).collect();
    let extended = arx_loss_extended(&y, &late, 2, 1, 100).unwrap();
    assert_eq!(extended.samples, 100);
    assert!(extended.loss < 1e-20, "{}", extended.loss);
    let plain = arx_loss(&y, &late, 2, 100).unwrap();
    assert!(plain.loss > 1e-3, "{}", plain.loss);
    // The extra coefficient costs a row at the window's old end.
    assert_eq!(arx_loss(&y, &late, 2, 1000).unwrap().samples, 199);
    assert_eq!(
        arx_loss_extended(&y, &late, 2, 1, 1000).unwrap().samples,
        198
    );
}
