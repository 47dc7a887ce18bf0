//! Seeded random waypoints (Table I's protocol, and any run of random goals).

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `n` distinct waypoints uniform in the ball of `radius` around `centre`, seeded. Points closer
/// than a millionth of the radius to an earlier one are drawn again. A radius that is not finite
/// and positive, or a centre that is not finite, gives no waypoints (never a loop without end).
#[must_use]
pub fn random_waypoints(
    centre: &Point3<f64>,
    radius: f64,
    n: usize,
    seed: u64,
) -> Vec<Point3<f64>> {
    if !(radius.is_finite() && radius > 0.0 && centre.coords.iter().all(|c| c.is_finite())) {
        return Vec::new();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out: Vec<Point3<f64>> = Vec::with_capacity(n);
    let apart = 1e-6 * radius;
    while out.len() < n {
        let v = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if v.norm_squared() <= 1.0 {
            let p = centre + v * radius;
            if out.iter().all(|q| (q - p).norm() > apart) {
                out.push(p);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn waypoints_are_seeded_inside_the_ball_and_degenerate_balls_give_none() {
        let c = Point3::new(0.01, -0.02, 0.1);
        let a = random_waypoints(&c, 0.025, 50, 7);
        assert_eq!(a.len(), 50);
        assert!(a.iter().all(|p| (p - c).norm() <= 0.025));
        assert_eq!(a, random_waypoints(&c, 0.025, 50, 7));
        assert_ne!(a, random_waypoints(&c, 0.025, 50, 8));
        assert!(random_waypoints(&c, 0.0, 5, 1).is_empty());
        assert!(random_waypoints(&c, f64::NAN, 5, 1).is_empty());
        assert!(random_waypoints(&Point3::new(f64::INFINITY, 0.0, 0.0), 1.0, 5, 1).is_empty());
    }
}
