//! Estimating a log's camera lag from its own pairs ([`Lag::Auto`](super::Lag::Auto)).
//!
//! A step moves the grasp frame by about J·ȧ, J the grasp's Jacobian, which changes little over
//! a walk around one grasp. So at the true lag the observed motions Ẋ are, up to tracking noise
//! and the walk's curvature, a linear function of the steps that caused them, and at any other lag
//! they are a linear function of *other* steps. For each lag L of 0 to [`MAX_LAG`](super::MAX_LAG)
//! the log's pairs at L are fitted by least squares with Ẋ ≈ A·ȧ + b (A 6 × actuators, b the
//! bias; Ẋ's six values the translation, m, and the rotation vector times
//! [`STEP_LEVER`](super::STEP_LEVER), so that all six are metres), and the lag whose fit has the
//! highest R² (pooled over the six values: one minus the residual sum of squares over the total
//! about the mean) is the estimate.
//!
//! How sharp the peak is depends on the steps. Independent random steps (`dexmanip run explore`)
//! are uncorrelated from one step to the next, so at a wrong lag ȧ says nothing of Ẋ and the R²
//! there is near 0 while the true lag's is near 1. Smooth steps (a write run: Alg. 1's steps along a
//! stroke change little from one iteration to the next) are nearly the same at neighbouring
//! lags, so the neighbours fit almost as well: the estimate is still the true lag when tracking is
//! clean, but the margin ([`LagEstimate::margin`]) is small (under 0.04 for steps that turn by
//! 0.2 rad an iteration or less), and tracking noise can move the peak (steps turning 0.02 rad an
//! iteration under 0.1 mm of noise: lag 0 found for 2, in two seeds of three). Such a mistake
//! costs such steps little, since neighbouring steps are nearly the same step, but it is no
//! estimate. [`LagEstimate::is_sharp`] says whether the margin is at least [`SHARP_MARGIN`]; when
//! it is not, estimate the lag on an explore run of the same rig and give it.
//!
//! The fit is global: one A for the whole log. A walk around one grasp (an explore run) keeps J
//! nearly constant; a log that moves far across the workspace, or over several contact triangles,
//! fits worse at every lag, which lowers the R² but not, as long as each lag is fitted alike, the
//! lag of the peak.

use serde::Serialize;

use super::{LogPairs, STEP_LEVER};

/// The fewest pairs a lag's fit is made from: with fewer the R² of a 4-parameter fit per value
/// (three actuators and a bias) is mostly chance. 30 pairs is one second of steps at 30 Hz.
pub const MIN_FIT_PAIRS: usize = 30;

/// The least margin of the best lag's R² over every other lag's for [`LagEstimate::is_sharp`].
/// Measured on the unit tests' linear plant (300 steps, tracking noise 0–0.1 mm and 0–1 mrad):
/// random steps of 0.01–0.03 rad give margins of 0.89 and more; smooth steps whose direction
/// turns by 0.02–0.2 rad an iteration give 10⁻⁵–0.04, and 0.5 rad an iteration 0.2.
pub const SHARP_MARGIN: f64 = 0.1;

/// The linear fit of the pairs at one lag.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LagFit {
    /// The lag, iterations.
    pub lag: usize,
    /// The pairs at this lag.
    pub pairs: usize,
    /// The R² of Ẋ ≈ A·ȧ + b over them; `None` with fewer than [`MIN_FIT_PAIRS`] pairs, or no
    /// motion at all.
    pub r2: Option<f64>,
}

impl LagFit {
    /// The fit of `pairs`.
    pub(super) fn of(pairs: &LogPairs) -> Self {
        Self {
            lag: pairs.lag,
            pairs: pairs.kept(),
            r2: r2(pairs),
        }
    }
}

/// A lag estimated from a log: the lag with the best linear fit, and the fit of every lag tried.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LagEstimate {
    /// The lag estimated, iterations.
    pub lag: usize,
    /// The fit of every lag tried, by lag from 0.
    pub fits: Vec<LagFit>,
}

impl LagEstimate {
    /// The R² at the estimated lag.
    #[must_use]
    pub fn r2(&self) -> f64 {
        self.fits
            .iter()
            .find(|f| f.lag == self.lag)
            .and_then(|f| f.r2)
            .unwrap_or(0.0)
    }

    /// How far the best R² is above the best of the other lags (`None`: no other lag had enough
    /// pairs to fit).
    #[must_use]
    pub fn margin(&self) -> Option<f64> {
        self.fits
            .iter()
            .filter(|f| f.lag != self.lag)
            .filter_map(|f| f.r2)
            .reduce(f64::max)
            .map(|other| self.r2() - other)
    }

    /// Whether the peak is sharp: the margin is at least [`SHARP_MARGIN`] (see the module docs).
    #[must_use]
    pub fn is_sharp(&self) -> bool {
        self.margin().is_some_and(|m| m >= SHARP_MARGIN)
    }
}

impl std::fmt::Display for LagEstimate {
    /// `lag 2 frames (R² 0.930; lag 0: 0.410, lag 1: 0.620, …, lag 9: too few pairs (12))`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "lag {} frame{} (R² {:.3}",
            self.lag,
            if self.lag == 1 { "" } else { "s" },
            self.r2()
        )?;
        let mut sep = "; ";
        for fit in self.fits.iter().filter(|x| x.lag != self.lag) {
            match fit.r2 {
                Some(r2) => write!(f, "{sep}lag {}: {r2:.3}", fit.lag)?,
                None if fit.pairs < MIN_FIT_PAIRS => {
                    write!(f, "{sep}lag {}: too few pairs ({})", fit.lag, fit.pairs)?;
                }
                None => write!(f, "{sep}lag {}: no motion to fit", fit.lag)?,
            }
            sep = ", ";
        }
        f.write_str(")")
    }
}

/// Ẋ of a pair as six metres: the translation and the rotation vector times [`STEP_LEVER`].
fn motion_of(features: &[f64; grasp_frame::FEATURE_COUNT]) -> [f64; 6] {
    let s = &features[9..15];
    [
        s[0],
        s[1],
        s[2],
        STEP_LEVER * s[3],
        STEP_LEVER * s[4],
        STEP_LEVER * s[5],
    ]
}

/// The R² of the least-squares fit Ẋ ≈ A·ȧ + b over `pairs` (see the module docs).
fn r2(pairs: &LogPairs) -> Option<f64> {
    use nalgebra::{DMatrix, DVector};
    let n = pairs.kept();
    let m = pairs.actuators?;
    if n < MIN_FIT_PAIRS || m == 0 {
        return None;
    }
    // Centred: the bias is the means' difference, so only A is solved for.
    let mut a_mean = DVector::<f64>::zeros(m);
    let mut y_mean = DVector::<f64>::zeros(6);
    for (f, t) in pairs.features.iter().zip(&pairs.targets) {
        a_mean += DVector::from_column_slice(t);
        y_mean += DVector::from_column_slice(&motion_of(f));
    }
    a_mean /= n as f64;
    y_mean /= n as f64;
    let centred = |f: &[f64; grasp_frame::FEATURE_COUNT], t: &[f64]| {
        (
            DVector::from_column_slice(t) - &a_mean,
            DVector::from_column_slice(&motion_of(f)) - &y_mean,
        )
    };
    let mut s_aa = DMatrix::<f64>::zeros(m, m);
    let mut s_ay = DMatrix::<f64>::zeros(m, 6);
    let mut total = 0.0;
    for (f, t) in pairs.features.iter().zip(&pairs.targets) {
        let (a, y) = centred(f, t);
        s_aa += &a * a.transpose();
        s_ay += &a * y.transpose();
        total += y.norm_squared();
    }
    if !(total.is_finite() && total > 0.0) {
        return None;
    }
    // The least-squares A (m × 6, Ẋ = Aᵀ·ȧ): the pseudo-inverse keeps a log whose steps span
    // fewer than m directions (one actuator never moved) fittable.
    let svd = s_aa.svd(true, true);
    let eps = svd.singular_values.max() * 1e-12;
    let a = svd.solve(&s_ay, eps).ok()?;
    let mut residual = 0.0;
    for (f, t) in pairs.features.iter().zip(&pairs.targets) {
        let (da, y) = centred(f, t);
        residual += (y - a.transpose() * da).norm_squared();
    }
    let r2 = 1.0 - residual / total;
    r2.is_finite().then_some(r2)
}
