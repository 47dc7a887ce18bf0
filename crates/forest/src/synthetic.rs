//! A seeded synthetic multi-output regression set, for examples, benches and the scikit-learn
//! comparison: 15 features → 3 outputs, smooth and nonlinear, with noise and redundant features.
//!
//! Ten base features b₀…b₉ are uniform on [0, 1); five more are redundant functions of them:
//! b₀ + b₁, 2·b₂ (an exact monotone copy: it ties with b₂ at every split), b₃ − b₄, sin 3b₅ and
//! b₆·b₇. The targets (noise ε Gaussian, standard deviations 1, 0.5, 0.5):
//!
//! - y₀ = 10 sin(π b₀ b₁) + 20 (b₂ − ½)² + 10 b₃ + 5 b₄ + ε₀ (Friedman's first function),
//! - y₁ = 5 cos(2 b₅ + b₆) · b₇ + 3 b₈² + ε₁,
//! - y₂ = 4 tanh(2 (b₀ − b₅)) + 2 b₉ b₃ + ε₂.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::data::{Dataset, Matrix};
use crate::error::Result;

/// The feature names of [`regression_15x3`]: `b0`…`b9`, then the redundant ones.
pub const FEATURE_NAMES: [&str; 15] = [
    "b0",
    "b1",
    "b2",
    "b3",
    "b4",
    "b5",
    "b6",
    "b7",
    "b8",
    "b9",
    "b0_plus_b1",
    "b2_twice",
    "b3_minus_b4",
    "sin_3b5",
    "b6_times_b7",
];

/// The target names of [`regression_15x3`].
pub const TARGET_NAMES: [&str; 3] = ["y0", "y1", "y2"];

/// `n_rows` rows of the set described in the module docs, drawn from the ChaCha8 stream of
/// `seed`, with names.
///
/// # Errors
/// [`ForestError::Empty`](crate::ForestError::Empty) for `n_rows = 0`.
pub fn regression_15x3(n_rows: usize, seed: u64) -> Result<Dataset> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut x = Vec::with_capacity(n_rows * 15);
    let mut y = Vec::with_capacity(n_rows * 3);
    for _ in 0..n_rows {
        let b: [f64; 10] = std::array::from_fn(|_| rng.random::<f64>());
        x.extend_from_slice(&b);
        x.extend_from_slice(&[
            b[0] + b[1],
            2.0 * b[2],
            b[3] - b[4],
            (3.0 * b[5]).sin(),
            b[6] * b[7],
        ]);
        let pi = std::f64::consts::PI;
        y.push(
            10.0 * (pi * b[0] * b[1]).sin()
                + 20.0 * (b[2] - 0.5).powi(2)
                + 10.0 * b[3]
                + 5.0 * b[4]
                + gaussian(&mut rng),
        );
        y.push(
            5.0 * (2.0 * b[5] + b[6]).cos() * b[7] + 3.0 * b[8] * b[8] + 0.5 * gaussian(&mut rng),
        );
        y.push(4.0 * (2.0 * (b[0] - b[5])).tanh() + 2.0 * b[9] * b[3] + 0.5 * gaussian(&mut rng));
    }
    Dataset::new(Matrix::new(n_rows, 15, x)?, Matrix::new(n_rows, 3, y)?)?
        .with_feature_names(FEATURE_NAMES)?
        .with_target_names(TARGET_NAMES)
}

/// A standard normal draw (Box–Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shape_names_and_seeding() {
        let a = regression_15x3(50, 1).unwrap();
        assert_eq!((a.n_rows(), a.n_features(), a.n_outputs()), (50, 15, 3));
        assert_eq!(a.feature_names().unwrap()[11], "b2_twice");
        assert_eq!(a, regression_15x3(50, 1).unwrap());
        assert_ne!(a, regression_15x3(50, 2).unwrap());
        let r = a.x().row(3).unwrap();
        assert!((r[11] - 2.0 * r[2]).abs() < 1e-15);
        assert!(regression_15x3(0, 1).is_err());
    }
}
