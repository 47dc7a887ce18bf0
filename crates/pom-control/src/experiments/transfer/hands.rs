//! Mismatched hands: seeded draws of plausible build and wear errors around a hand model, and
//! named single-factor hands (one factor at one end of its range) that attribute a failure.

use std::f64::consts::PI;
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use underactuated_energy::{FingerSpec, GraspSettings, HandModel, HandSpec};

use super::super::paper::{CONTACT_CHANGES, TABLE_ONE, WRITING_OBJECT, WRITING_POM_HEIGHT};
use super::super::{ExperimentError, Plant, start_grasp, triangle};
use crate::sim::Simulation;

/// Pulley radii (actuator and joints): each multiplied by `1 + u`, `u` uniform in ±15 %.
pub const PULLEY_RANGE: f64 = 0.15;
/// Link lengths: each plus a uniform offset in ±5 mm, m.
pub const LINK_RANGE: f64 = 5e-3;
/// Finger bases (proximal pivots): each coordinate plus a uniform offset in ±3 mm, m.
pub const BASE_RANGE: f64 = 3e-3;
/// Spring stiffnesses: each multiplied by a log-uniform factor in [0.5, 2] (symmetric in ratio:
/// halving is as likely as doubling).
pub const SPRING_RANGE: (f64, f64) = (0.5, 2.0);
/// Spring rest angles: each plus a uniform offset in ±0.3 rad.
pub const REST_RANGE: f64 = 0.3;
/// The fingertip's radius (the distance of the contact from the tip-arc centre, the end of the
/// last link): plus a uniform offset in ±2 mm, m.
pub const TIP_RADIUS_RANGE: f64 = 2e-3;
/// The contact's angle on the tip arc: the contact point and its normal both turn by a uniform
/// angle in ±10°, rad.
pub const CONTACT_ANGLE_RANGE: f64 = 10.0 * PI / 180.0;
/// The finger plane's azimuth (`closing_azimuth`): plus a uniform angle in ±3°, rad.
pub const AZIMUTH_RANGE: f64 = 3.0 * PI / 180.0;
/// The softest series tendon stiffness drawn, N/m. The tendon's compliance `1/k_t` is drawn
/// uniform in `[0, 1/15 kN/m]` (compliances add in series, so uniform compliance spreads the
/// draws evenly over how much the tendon stretches); a compliance below
/// [`RIGID_TENDON_COMPLIANCE`] is a rigid tendon.
pub const TENDON_STIFFNESS_MIN: f64 = 15e3;
/// Compliances below this (stiffer than 10 MN/m, a stretch under 5 µm at 50 N) are rigid
/// tendons, m/N.
pub const RIGID_TENDON_COMPLIANCE: f64 = 1e-7;
/// The most draws of one hand before [`mismatched_hands`] gives up.
pub const MAX_DRAWS_PER_HAND: usize = 50;

/// One kind of build or wear error, as the single-factor hands vary it (every finger alike).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Factor {
    /// r_a of every finger.
    ActuatorPulleys,
    /// The proximal joint pulleys.
    ProximalPulleys,
    /// The distal (last) joint pulleys.
    DistalPulleys,
    /// The proximal links.
    ProximalLinks,
    /// The distal (last) links.
    DistalLinks,
    /// The bases, moved radially away from (or towards) the palm centre.
    Bases,
    /// The proximal springs.
    ProximalSprings,
    /// The distal (last) springs.
    DistalSprings,
    /// Every spring's rest angle.
    RestAngles,
    /// The fingertip radius.
    TipRadius,
    /// The contact's angle on the tip arc (point and normal).
    ContactAngle,
    /// The finger planes' azimuths, all turned the same way.
    Azimuths,
    /// The series tendon stiffness (a rigid tendon made elastic).
    TendonStiffness,
}

impl Factor {
    /// Every factor, in a fixed order.
    pub const ALL: [Factor; 13] = [
        Factor::ActuatorPulleys,
        Factor::ProximalPulleys,
        Factor::DistalPulleys,
        Factor::ProximalLinks,
        Factor::DistalLinks,
        Factor::Bases,
        Factor::ProximalSprings,
        Factor::DistalSprings,
        Factor::RestAngles,
        Factor::TipRadius,
        Factor::ContactAngle,
        Factor::Azimuths,
        Factor::TendonStiffness,
    ];

    /// The factor's name in hand names and tables.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Factor::ActuatorPulleys => "actuator pulleys",
            Factor::ProximalPulleys => "proximal pulleys",
            Factor::DistalPulleys => "distal pulleys",
            Factor::ProximalLinks => "proximal links",
            Factor::DistalLinks => "distal links",
            Factor::Bases => "bases (radial)",
            Factor::ProximalSprings => "proximal springs",
            Factor::DistalSprings => "distal springs",
            Factor::RestAngles => "rest angles",
            Factor::TipRadius => "tip radius",
            Factor::ContactAngle => "contact angle",
            Factor::Azimuths => "finger-plane azimuths",
            Factor::TendonStiffness => "tendon stiffness",
        }
    }

    /// The ends of the factor's range, as (label, value): relative for pulleys, m for lengths,
    /// a factor for springs, rad for angles, N/m for the tendon (whose other end, rigid, is the
    /// nominal hand).
    fn ends(self) -> Vec<(String, f64)> {
        let pm = |v: f64, unit: &str, shown: f64| {
            vec![
                (format!("+{shown}{unit}"), v),
                (format!("−{shown}{unit}"), -v),
            ]
        };
        match self {
            Factor::ActuatorPulleys | Factor::ProximalPulleys | Factor::DistalPulleys => {
                pm(PULLEY_RANGE, " %", 100.0 * PULLEY_RANGE)
            }
            Factor::ProximalLinks | Factor::DistalLinks => pm(LINK_RANGE, " mm", 1e3 * LINK_RANGE),
            Factor::Bases => pm(BASE_RANGE, " mm", 1e3 * BASE_RANGE),
            Factor::ProximalSprings | Factor::DistalSprings => vec![
                (format!("×{}", SPRING_RANGE.0), SPRING_RANGE.0),
                (format!("×{}", SPRING_RANGE.1), SPRING_RANGE.1),
            ],
            Factor::RestAngles => pm(REST_RANGE, " rad", REST_RANGE),
            Factor::TipRadius => pm(TIP_RADIUS_RANGE, " mm", 1e3 * TIP_RADIUS_RANGE),
            Factor::ContactAngle => pm(CONTACT_ANGLE_RANGE, "°", 10.0),
            Factor::Azimuths => pm(AZIMUTH_RANGE, "°", 3.0),
            Factor::TendonStiffness => vec![("15 kN/m".to_owned(), TENDON_STIFFNESS_MIN)],
        }
    }

    /// Applies the factor at `value` (as [`Factor::ends`]) to one finger.
    fn apply(self, f: &mut FingerSpec, value: f64) {
        let last = f.joints.len() - 1;
        match self {
            Factor::ActuatorPulleys => f.actuator_radius *= 1.0 + value,
            Factor::ProximalPulleys => f.joints[0].pulley_radius *= 1.0 + value,
            Factor::DistalPulleys => f.joints[last].pulley_radius *= 1.0 + value,
            Factor::ProximalLinks => f.joints[0].link_length += value,
            Factor::DistalLinks => f.joints[last].link_length += value,
            Factor::Bases => {
                let (x, y) = (f.base[0], f.base[1]);
                let r = x.hypot(y);
                // Radially outward; a base at the palm centre moves against its closing
                // direction (outward along its own plane).
                let (ux, uy) = if r > 1e-9 {
                    (x / r, y / r)
                } else {
                    let (s, c) = f.closing_azimuth.sin_cos();
                    (-c, -s)
                };
                f.base[0] += value * ux;
                f.base[1] += value * uy;
            }
            Factor::ProximalSprings => f.joints[0].stiffness *= value,
            Factor::DistalSprings => f.joints[last].stiffness *= value,
            Factor::RestAngles => {
                for j in &mut f.joints {
                    j.rest_angle += value;
                }
            }
            Factor::TipRadius => set_tip(f, |r, a| (r + value, a)),
            Factor::ContactAngle => {
                set_tip(f, |r, a| (r, a + value));
                f.contact_normal_angle += value;
            }
            Factor::Azimuths => f.closing_azimuth += value,
            Factor::TendonStiffness => f.tendon_stiffness = Some(value),
        }
    }
}

/// The tip offset in polar form (radius from the end of the last link, angle from the link's
/// axis towards flexion) changed by `change`. A zero offset has the contact normal's angle.
fn set_tip(f: &mut FingerSpec, change: impl Fn(f64, f64) -> (f64, f64)) {
    let [along, towards] = f.tip_offset;
    let r = along.hypot(towards);
    let a = if r > 1e-12 {
        towards.atan2(along)
    } else {
        f.contact_normal_angle
    };
    let (r, a) = change(r, a);
    let (s, c) = a.sin_cos();
    f.tip_offset = [r * c, r * s];
}

/// A plant hand other than the map's model, with the name reports give it.
#[derive(Debug, Clone)]
pub struct MismatchedHand {
    /// The hand's name (also its model's `name`).
    pub name: String,
    /// The hand.
    pub model: Arc<HandModel>,
}

/// The hands of [`mismatched_hands`] and how many draws were refused.
#[derive(Debug, Clone)]
pub struct MismatchedHands {
    /// The hands, in draw order.
    pub hands: Vec<MismatchedHand>,
    /// Draws refused (invalid, or unable to grasp the paper's objects) and drawn again.
    pub redraws: usize,
}

/// Draws one hand around `base`: every finger's every parameter independently, in a fixed order
/// (finger by finger: actuator pulley; per joint pulley, link, spring, rest angle; base x, y, z;
/// tip radius; contact angle; azimuth; tendon compliance), each by its range's distribution
/// (the constants of this module).
fn draw(base: &HandSpec, rng: &mut ChaCha8Rng) -> HandSpec {
    let mut spec = base.clone();
    let (ln_lo, ln_hi) = (SPRING_RANGE.0.ln(), SPRING_RANGE.1.ln());
    for f in &mut spec.fingers {
        f.actuator_radius *= 1.0 + rng.random_range(-PULLEY_RANGE..=PULLEY_RANGE);
        for j in &mut f.joints {
            j.pulley_radius *= 1.0 + rng.random_range(-PULLEY_RANGE..=PULLEY_RANGE);
            j.link_length += rng.random_range(-LINK_RANGE..=LINK_RANGE);
            j.stiffness *= rng.random_range(ln_lo..=ln_hi).exp();
            j.rest_angle += rng.random_range(-REST_RANGE..=REST_RANGE);
        }
        for b in &mut f.base {
            *b += rng.random_range(-BASE_RANGE..=BASE_RANGE);
        }
        let dr = rng.random_range(-TIP_RADIUS_RANGE..=TIP_RADIUS_RANGE);
        let da = rng.random_range(-CONTACT_ANGLE_RANGE..=CONTACT_ANGLE_RANGE);
        set_tip(f, |r, a| (r + dr, a + da));
        f.contact_normal_angle += da;
        f.closing_azimuth += rng.random_range(-AZIMUTH_RANGE..=AZIMUTH_RANGE);
        let compliance = rng.random_range(0.0..=1.0 / TENDON_STIFFNESS_MIN);
        f.tendon_stiffness = (compliance >= RIGID_TENDON_COMPLIANCE).then(|| 1.0 / compliance);
    }
    spec
}

/// Whether `plant` can hold every object the transfer runs use: its start grasp of the five
/// Table I objects (POM 5 cm above), the writing object and the three triangles of the contact
/// change (their POM heights).
///
/// # Errors
/// The first object's [`ExperimentError`] (usually [`ExperimentError::Energy`]: no valid grasp).
pub fn check_grasps_paper_objects(plant: &Plant) -> Result<(), ExperimentError> {
    let mut objects: Vec<([f64; 3], f64)> = TABLE_ONE.iter().map(|o| (o.sides, 0.05)).collect();
    objects.push((WRITING_OBJECT, WRITING_POM_HEIGHT));
    objects.extend(CONTACT_CHANGES.iter().map(|c| (c.sides, c.pom_height)));
    for (sides, h) in objects {
        let start = start_grasp(plant, &triangle(sides)?)?;
        Simulation::new(start, h)?;
    }
    Ok(())
}

/// `n` hands drawn around `base` (each parameter of each finger independently, see the
/// constants of this module for the ranges and distributions), each a valid [`HandModel`] that
/// can grasp the paper's objects under `settings` ([`check_grasps_paper_objects`]); a draw that
/// is not is drawn again and counted. Hand `k` is drawn from its own stream of the seed (ChaCha8,
/// stream `k`), so the first hands of a longer list are the hands of a shorter one. Hand `k` is
/// named "`<base name>`, mismatched #`k` (seed `seed`)".
///
/// # Errors
/// [`ExperimentError::NoValidHand`] when [`MAX_DRAWS_PER_HAND`] draws of one hand are all
/// refused.
pub fn mismatched_hands(
    base: &HandModel,
    settings: GraspSettings,
    n: usize,
    seed: u64,
) -> Result<MismatchedHands, ExperimentError> {
    draw_hands(base, settings, n, seed, MAX_DRAWS_PER_HAND)
}

/// [`mismatched_hands`] with at most `max_draws` draws per hand.
fn draw_hands(
    base: &HandModel,
    settings: GraspSettings,
    n: usize,
    seed: u64,
    max_draws: usize,
) -> Result<MismatchedHands, ExperimentError> {
    let mut hands = Vec::with_capacity(n);
    let mut redraws = 0;
    let base_spec = base.spec();
    for k in 0..n {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(k as u64);
        let name = format!("{}, mismatched #{k} (seed {seed})", base_spec.name);
        let mut found = None;
        for _ in 0..max_draws {
            let mut spec = draw(base_spec, &mut rng);
            spec.name.clone_from(&name);
            if let Some(model) = accept(&spec, settings) {
                found = Some(model);
                break;
            }
            redraws += 1;
        }
        let model = found.ok_or(ExperimentError::NoValidHand {
            hand: k,
            draws: max_draws,
        })?;
        hands.push(MismatchedHand { name, model });
    }
    Ok(MismatchedHands { hands, redraws })
}

/// The spec as a hand that grasps the paper's objects under `settings`, or `None`.
fn accept(spec: &HandSpec, settings: GraspSettings) -> Option<Arc<HandModel>> {
    let model = Arc::new(spec.build().ok()?);
    let plant = Plant {
        model: Arc::clone(&model),
        noise: 0.0,
        seed: 0,
        settings,
    };
    check_grasps_paper_objects(&plant).ok().map(|()| model)
}

/// The single-factor hands around `base`: each [`Factor`] at each end of its range (the tendon
/// at 15 kN/m; its other end is the rigid nominal), applied alike to every finger, all else
/// nominal; named "`<base name>`, `<factor>` `<end>`" (e.g. "…, tip radius +2 mm"). A hand that
/// cannot grasp the paper's objects under `settings` is left out and its name returned beside
/// the hands (it cannot be run; that is itself the finding).
///
/// # Errors
/// None today beyond what a future factor may need; the `Result` keeps the seam typed.
pub fn single_factor_hands(
    base: &HandModel,
    settings: GraspSettings,
) -> Result<(Vec<MismatchedHand>, Vec<String>), ExperimentError> {
    let mut hands = Vec::new();
    let mut refused = Vec::new();
    for factor in Factor::ALL {
        for (end, value) in factor.ends() {
            let mut spec = single_factor_spec(base.spec(), factor, value);
            let name = format!("{}, {} {end}", base.spec().name, factor.label());
            spec.name.clone_from(&name);
            match accept(&spec, settings) {
                Some(model) => hands.push(MismatchedHand { name, model }),
                None => refused.push(name),
            }
        }
    }
    Ok((hands, refused))
}

/// `base` with `factor` at `value` on every finger.
fn single_factor_spec(base: &HandSpec, factor: Factor, value: f64) -> HandSpec {
    let mut spec = base.clone();
    for f in &mut spec.fingers {
        factor.apply(f, value);
    }
    spec
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;
    use underactuated_energy::ValidityRule;

    /// Which factors differ between two specs of the same layout, finger by finger.
    fn differing(a: &FingerSpec, b: &FingerSpec) -> BTreeSet<Factor> {
        let mut out = BTreeSet::new();
        let ne = |x: f64, y: f64| (x - y).abs() > 1e-12;
        let last = a.joints.len() - 1;
        let (ja, jb) = (&a.joints, &b.joints);
        let mut add = |c: bool, f: Factor| {
            if c {
                out.insert(f);
            }
        };
        add(
            ne(a.actuator_radius, b.actuator_radius),
            Factor::ActuatorPulleys,
        );
        add(
            ne(ja[0].pulley_radius, jb[0].pulley_radius),
            Factor::ProximalPulleys,
        );
        add(
            ne(ja[last].pulley_radius, jb[last].pulley_radius),
            Factor::DistalPulleys,
        );
        add(
            ne(ja[0].link_length, jb[0].link_length),
            Factor::ProximalLinks,
        );
        add(
            ne(ja[last].link_length, jb[last].link_length),
            Factor::DistalLinks,
        );
        add(
            a.base.iter().zip(&b.base).any(|(x, y)| ne(*x, *y)),
            Factor::Bases,
        );
        add(
            ne(ja[0].stiffness, jb[0].stiffness),
            Factor::ProximalSprings,
        );
        add(
            ne(ja[last].stiffness, jb[last].stiffness),
            Factor::DistalSprings,
        );
        add(
            ja.iter()
                .zip(jb)
                .any(|(x, y)| ne(x.rest_angle, y.rest_angle)),
            Factor::RestAngles,
        );
        let r = |f: &FingerSpec| f.tip_offset[0].hypot(f.tip_offset[1]);
        add(ne(r(a), r(b)), Factor::TipRadius);
        add(
            ne(a.contact_normal_angle, b.contact_normal_angle),
            Factor::ContactAngle,
        );
        add(ne(a.closing_azimuth, b.closing_azimuth), Factor::Azimuths);
        add(
            a.tendon_stiffness != b.tendon_stiffness,
            Factor::TendonStiffness,
        );
        // Joint limits and nominal angles are never drawn.
        for (x, y) in ja.iter().zip(jb) {
            assert!(!ne(x.lower, y.lower) && !ne(x.upper, y.upper) && x.nominal == y.nominal);
        }
        out
    }

    fn paper() -> GraspSettings {
        GraspSettings::with_rule(ValidityRule::paper())
    }

    #[test]
    fn every_single_factor_hand_changes_its_factor_and_only_it_on_every_finger() {
        let base = HandModel::model_o();
        let (hands, refused) = single_factor_hands(&base, paper()).unwrap();
        // 12 factors at two ends, the tendon at one.
        assert_eq!(hands.len() + refused.len(), 25);
        for h in &hands {
            let factor = Factor::ALL
                .into_iter()
                .find(|f| h.name.contains(f.label()))
                .unwrap();
            assert_eq!(h.model.spec().name, h.name);
            for (a, b) in base.spec().fingers.iter().zip(&h.model.spec().fingers) {
                assert_eq!(differing(a, b), BTreeSet::from([factor]), "{}", h.name);
            }
        }
        // The ends are the range's ends: the +15 % proximal pulleys and the −2 mm tip.
        let find = |s: &str| hands.iter().find(|h| h.name.ends_with(s)).unwrap();
        let p = find("proximal pulleys +15 %").model.spec().fingers[0].joints[0].pulley_radius;
        assert!((p / base.spec().fingers[0].joints[0].pulley_radius - 1.15).abs() < 1e-12);
        let t = find("tip radius −2 mm").model.spec().fingers[1].tip_offset;
        assert!((t[0].hypot(t[1]) - (0.0105 - 0.002)).abs() < 1e-12);
        let b = find("bases (radial) +3 mm").model.spec().fingers[2].base;
        let b0 = base.spec().fingers[2].base;
        assert!((b[0].hypot(b[1]) - b0[0].hypot(b0[1]) - 0.003).abs() < 1e-12);
        assert!((b[2] - b0[2]).abs() < 1e-15, "radial: the height is kept");
    }

    #[test]
    fn drawn_hands_respect_the_ranges_vary_every_factor_and_grasp_the_objects() {
        let base = HandModel::model_o();
        let drawn = mismatched_hands(&base, paper(), 3, 11).unwrap();
        assert_eq!(drawn.hands.len(), 3);
        for h in &drawn.hands {
            assert!(h.name.contains("mismatched #") && h.name.contains("seed 11"));
            let plant = Plant {
                model: Arc::clone(&h.model),
                ..Plant::with_rule(ValidityRule::paper())
            };
            check_grasps_paper_objects(&plant).unwrap();
            for (a, b) in base.spec().fingers.iter().zip(&h.model.spec().fingers) {
                // Each parameter drawn independently: all factors differ on every finger.
                assert_eq!(differing(a, b).len(), Factor::ALL.len(), "{}", h.name);
                assert!((b.actuator_radius / a.actuator_radius - 1.0).abs() <= PULLEY_RANGE);
                for (ja, jb) in a.joints.iter().zip(&b.joints) {
                    assert!((jb.pulley_radius / ja.pulley_radius - 1.0).abs() <= PULLEY_RANGE);
                    assert!((jb.link_length - ja.link_length).abs() <= LINK_RANGE);
                    let k = jb.stiffness / ja.stiffness;
                    assert!((SPRING_RANGE.0..=SPRING_RANGE.1).contains(&k));
                    assert!((jb.rest_angle - ja.rest_angle).abs() <= REST_RANGE);
                }
                for (x, y) in a.base.iter().zip(&b.base) {
                    assert!((x - y).abs() <= BASE_RANGE);
                }
                let r = |f: &FingerSpec| f.tip_offset[0].hypot(f.tip_offset[1]);
                assert!((r(b) - r(a)).abs() <= TIP_RADIUS_RANGE + 1e-15);
                let da = b.contact_normal_angle - a.contact_normal_angle;
                assert!(da.abs() <= CONTACT_ANGLE_RANGE);
                // The contact point turns with its normal.
                let angle = |f: &FingerSpec| f.tip_offset[1].atan2(f.tip_offset[0]);
                assert!((angle(b) - angle(a) - da).abs() < 1e-12);
                assert!((b.closing_azimuth - a.closing_azimuth).abs() <= AZIMUTH_RANGE);
                let k = b.tendon_stiffness.unwrap();
                assert!(k >= TENDON_STIFFNESS_MIN * (1.0 - 1e-12));
            }
        }
    }

    #[test]
    fn the_same_seed_draws_the_same_hands_and_another_seed_others() {
        let base = HandModel::model_o();
        let json = |n, seed| -> Vec<String> {
            mismatched_hands(&base, paper(), n, seed)
                .unwrap()
                .hands
                .iter()
                .map(|h| h.model.to_json())
                .collect()
        };
        let two = json(2, 5);
        assert_eq!(two, json(2, 5));
        // Hand k is its own stream: a shorter list is the start of a longer one.
        assert_eq!(json(1, 5)[..], two[..1]);
        assert_ne!(two[0], two[1]);
        assert_ne!(json(1, 6)[0], two[0]);
    }

    #[test]
    fn a_hand_that_cannot_grasp_is_redrawn_or_refused() {
        // Bases ten times as far out cannot reach the paper's objects: every draw is refused.
        let mut spec = HandModel::model_o().spec().clone();
        for f in &mut spec.fingers {
            f.base[0] *= 10.0;
            f.base[1] *= 10.0;
        }
        let tiny = spec.build().unwrap();
        let e = draw_hands(&tiny, paper(), 1, 0, 3).unwrap_err();
        assert!(
            matches!(e, ExperimentError::NoValidHand { hand: 0, draws: 3 }),
            "{e}"
        );
    }
}
