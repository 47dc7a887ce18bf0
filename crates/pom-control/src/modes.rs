//! Manipulation modes (Morgan et al., T-RO 2021): each iteration classified from what Alg. 1
//! observes as [`Mode::Normal`], [`Mode::Slip`], [`Mode::Stuck`] or [`Mode::Drop`], by a
//! [`ModeClassifier`] with [`ModeParams`].
//!
//! The classifier sees only what the executor already has — the contact triangle T observed, the
//! POM before and after the step, the POM motion the step was planned for and the step sent — so
//! it works the same on the simulated loop and on a real hand. It keeps its window in a fixed
//! array: classifying allocates nothing.

use nalgebra::Point3;

/// The longest stuck window [`ModeParams::stuck_window`] may have: the classifier keeps its
/// window in a fixed array of this length, so that classifying allocates nothing.
pub const MAX_STUCK_WINDOW: usize = 128;

/// What an iteration's observation says the grasp did (T-RO 2021's manipulation modes).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// The contacts held (T as it was, within the tracker's noise) and the POM moved as the step
    /// was planned to move it, or no step was sent.
    #[default]
    Normal,
    /// T drifted: a side of the contact triangle is more than [`ModeParams::slip_drift`] off the
    /// T of the last reference (the goal's first observation, or the last slip). The contacts
    /// slid or rolled on the object.
    Slip,
    /// The POM moved less than [`ModeParams::stuck_fraction`] of the motion the last
    /// [`ModeParams::stuck_window`] steps were planned for, every one of them a real step.
    Stuck,
    /// A side of T jumped by more than [`ModeParams::drop_jump`] between two observations: the
    /// contacts came apart.
    Drop,
}

impl Mode {
    /// Every mode, in declaration order.
    pub const ALL: [Self; 4] = [Self::Normal, Self::Slip, Self::Stuck, Self::Drop];

    /// The mode's word, as a log writes it: `normal`, `slip`, `stuck`, `drop`.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Self::Normal => "normal",
            Self::Slip => "slip",
            Self::Stuck => "stuck",
            Self::Drop => "drop",
        }
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.label())
    }
}

/// Iterations of each [`Mode`]: a goal's in [`Outcome::modes`](crate::Outcome::modes), a run's
/// when added up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct ModeCounts {
    /// [`Mode::Normal`] iterations.
    pub normal: usize,
    /// [`Mode::Slip`] iterations.
    pub slip: usize,
    /// [`Mode::Stuck`] iterations.
    pub stuck: usize,
    /// [`Mode::Drop`] iterations.
    pub drop: usize,
}

impl ModeCounts {
    /// Counts one iteration of `mode`.
    pub fn add(&mut self, mode: Mode) {
        *self.get_mut(mode) += 1;
    }

    /// The iterations of `mode`.
    #[must_use]
    pub fn get(&self, mode: Mode) -> usize {
        match mode {
            Mode::Normal => self.normal,
            Mode::Slip => self.slip,
            Mode::Stuck => self.stuck,
            Mode::Drop => self.drop,
        }
    }

    fn get_mut(&mut self, mode: Mode) -> &mut usize {
        match mode {
            Mode::Normal => &mut self.normal,
            Mode::Slip => &mut self.slip,
            Mode::Stuck => &mut self.stuck,
            Mode::Drop => &mut self.drop,
        }
    }

    /// All classified iterations.
    #[must_use]
    pub fn total(&self) -> usize {
        self.normal + self.slip + self.stuck + self.drop
    }

    /// Adds another goal's (or run's) counts.
    pub fn merge(&mut self, other: &Self) {
        for m in Mode::ALL {
            *self.get_mut(m) += other.get(m);
        }
    }
}

/// The thresholds of the [`ModeClassifier`] and whether the executor reacts to the modes (SI:
/// metres, radians). [`ControllerParams::modes`](crate::ControllerParams::modes) carries them;
/// its `validate` checks them.
///
/// The defaults, and why:
///
/// - `slip_drift` = 2 mm. A rigid grasp keeps T (the paper's triangle constraint), so T moves
///   only by the tracker's noise: with σ per coordinate on each contact (0.2 mm for the simulated
///   tracker and the paper's finger markers' order), a side's length has σ√2 ≈ 0.28 mm and the
///   difference of two observations of it σ·2 = 0.4 mm; 2 mm is 5 of those σ (one false slip in
///   about 10⁶ iterations per side), and a fingertip that slides 2 mm on the object is a slip
///   the map was not asked about.
/// - `drop_jump` = 8 mm in one iteration. A contact that lets go leaves its fingertip free: the
///   finger closes at its step (≈ 0.2 rad per iteration on the Model O's actuators, several mm at
///   the tip) while the object falls (½ g t² = 5.4 mm in the first 1/30 s); no slip the grasp
///   survives moves a contact that far in one frame.
/// - `stuck_fraction` = 0.05 of the planned motion over `stuck_window` = 60 iterations (2 s at
///   30 Hz, a fifth of the paper's 300-iteration budget). A real hand moves the POM far less than
///   the map plans and stands still for a while at every reversal: on the twin's `realistic`
///   preset (compliant servos, backlash, tendon friction, two frames of camera latency) a small
///   learned map moves it at about a fifth of the plan, and over 15 iterations as little as 1 %
///   of it in stretches that then recover (`docs/executor.md` has the measurement). 60 steps
///   plan at least 18 mm (0.3 mm each, the default `carVel`'s slowest), and 5 % of that,
///   0.9 mm, is above the noise of one POM displacement (≈ 0.5 mm for σ = 0.2 mm).
/// - `stuck_min_step` = 1.5 mrad: one XM430 encoder tick (2π/4096). Smaller steps may not move a
///   servo at all, so an iteration whose largest step is below it restarts the stuck window
///   ("no motion despite steps").
/// - `react` = false: the modes are classified, counted and shown to observers, and nothing in
///   the loop changes (greedy stays bit for bit Alg. 1). With `react`, a slip restarts the
///   planner and the stall mark on the new T and t, stuck ends the goal as unreachable and a drop
///   ends it as dropped (`docs/executor.md`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct ModeParams {
    /// A side of T this far off the reference T is a slip, m.
    pub slip_drift: f64,
    /// A side of T that changes this much between two observations is a drop, m.
    pub drop_jump: f64,
    /// The fraction of the planned POM motion below which the window's motion is stuck.
    pub stuck_fraction: f64,
    /// The steps the stuck test looks back over, 1 to [`MAX_STUCK_WINDOW`].
    pub stuck_window: usize,
    /// The largest actuator step below which a step counts as none, rad.
    pub stuck_min_step: f64,
    /// Whether the executor reacts to the modes (off: they are only observed).
    pub react: bool,
}

impl Default for ModeParams {
    fn default() -> Self {
        Self {
            slip_drift: 2e-3,
            drop_jump: 8e-3,
            stuck_fraction: 0.05,
            stuck_window: 60,
            stuck_min_step: 2.0 * std::f64::consts::PI / 4096.0,
            react: false,
        }
    }
}

impl ModeParams {
    /// The defaults (see the type's docs): classify, do not react.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets the slip threshold, m.
    #[must_use]
    pub fn slip_drift(mut self, m: f64) -> Self {
        self.slip_drift = m;
        self
    }

    /// Sets the drop threshold, m.
    #[must_use]
    pub fn drop_jump(mut self, m: f64) -> Self {
        self.drop_jump = m;
        self
    }

    /// Sets the stuck test: the fraction of the planned motion over `window` steps.
    #[must_use]
    pub fn stuck(mut self, fraction: f64, window: usize) -> Self {
        self.stuck_fraction = fraction;
        self.stuck_window = window;
        self
    }

    /// Sets the smallest step that counts as one, rad.
    #[must_use]
    pub fn stuck_min_step(mut self, rad: f64) -> Self {
        self.stuck_min_step = rad;
        self
    }

    /// Sets whether the executor reacts to the modes.
    #[must_use]
    pub fn react(mut self, react: bool) -> Self {
        self.react = react;
        self
    }

    /// The first bad parameter: its name, value and what it must be.
    pub(crate) fn check(&self) -> Option<(&'static str, f64, &'static str)> {
        if !(self.slip_drift.is_finite() && self.slip_drift > 0.0) {
            return Some((
                "modes.slip_drift",
                self.slip_drift,
                "must be finite and > 0",
            ));
        }
        if !(self.drop_jump.is_finite() && self.drop_jump > self.slip_drift) {
            return Some((
                "modes.drop_jump",
                self.drop_jump,
                "must be finite and > modes.slip_drift",
            ));
        }
        if !(self.stuck_fraction > 0.0 && self.stuck_fraction <= 1.0) {
            return Some((
                "modes.stuck_fraction",
                self.stuck_fraction,
                "must lie in (0, 1]",
            ));
        }
        if !(1..=MAX_STUCK_WINDOW).contains(&self.stuck_window) {
            return Some((
                "modes.stuck_window",
                self.stuck_window as f64,
                "must lie in 1 to 128",
            ));
        }
        if !(self.stuck_min_step.is_finite() && self.stuck_min_step >= 0.0) {
            return Some((
                "modes.stuck_min_step",
                self.stuck_min_step,
                "must be finite and ≥ 0",
            ));
        }
        None
    }
}

/// What the classifier is told of one iteration i ≥ 1 (palm frame, m, rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeObservation {
    /// T's sides observed after the step, m.
    pub sides: [f64; 3],
    /// The POM observed before the step, m.
    pub before: Point3<f64>,
    /// The POM observed after it, m.
    pub after: Point3<f64>,
    /// The POM motion the step sent was planned for, m (the planner's Ẋ carried to the POM,
    /// scaled by how much of the requested step was sent).
    pub planned: f64,
    /// The largest |ȧ| sent, rad.
    pub largest_step: f64,
}

/// The evidence of a [`Mode::Stuck`]: the reason of the
/// [`Termination::Unreachable`](crate::Termination::Unreachable) it ends a goal with.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("stuck: the POM moved {moved} m in {iterations} steps planned to move it {planned} m")]
pub struct ObjectStuck {
    /// The steps looked back over.
    pub iterations: usize,
    /// How far the POM moved over them, m.
    pub moved: f64,
    /// How far they were planned to move it, m.
    pub planned: f64,
}

/// The evidence of a [`Mode::Drop`]: the reason of the
/// [`Termination::Dropped`](crate::Termination::Dropped) it ends a goal with.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("dropped: side {side} of the contact triangle changed by {jump} m in one iteration")]
pub struct ObjectDropped {
    /// The side that jumped (0: |p1p2|, 1: |p2p3|, 2: |p3p1|).
    pub side: usize,
    /// By how much, m.
    pub jump: f64,
}

/// Classifies each iteration of a goal into a [`Mode`] ([`ModeParams`] says how).
///
/// Call [`ModeClassifier::begin`] with a goal's first T, then [`ModeClassifier::classify`] once
/// per iteration after its observation. In order of precedence:
///
/// 1. **drop**: a side of T differs from the previous observation's by more than `drop_jump`
///    (a loop that only observes goes on watching T from there: the reference becomes this T and
///    the stuck window restarts);
/// 2. **slip**: a side differs from the reference T by more than `slip_drift`; the reference
///    becomes this T (so a slip is one iteration, then T is watched from where it slid to) and
///    the stuck window restarts (the POM's jump is neither progress nor its absence);
/// 3. **stuck**: the last `stuck_window` steps were all at least `stuck_min_step`, and the POM
///    moved (from before the oldest to after the newest) less than `stuck_fraction` of the sum
///    of their planned motions;
/// 4. **normal** otherwise. A step below `stuck_min_step` restarts the stuck window.
///
/// # Example
///
/// ```
/// use nalgebra::Point3;
/// use pom_control::{Mode, ModeClassifier, ModeObservation, ModeParams};
///
/// let mut c = ModeClassifier::new(ModeParams::new());
/// let t = [0.075, 0.080, 0.078];
/// c.begin(t);
/// let o = |sides, x| ModeObservation {
///     sides,
///     before: Point3::new(x, 0.0, 0.15),
///     after: Point3::new(x + 1e-3, 0.0, 0.15),
///     planned: 1e-3,
///     largest_step: 0.05,
/// };
/// assert_eq!(c.classify(&o(t, 0.0)), Mode::Normal);
/// assert_eq!(c.classify(&o([0.078, 0.080, 0.078], 1e-3)), Mode::Slip); // 3 mm on side 0
/// assert_eq!(c.classify(&o([0.078, 0.080, 0.090], 2e-3)), Mode::Drop); // 12 mm in one frame
/// ```
#[derive(Debug, Clone)]
pub struct ModeClassifier {
    params: ModeParams,
    reference: [f64; 3],
    previous: [f64; 3],
    /// The window: the POM before each of the last steps and the motion it was planned for.
    window: [(Point3<f64>, f64); MAX_STUCK_WINDOW],
    /// Steps in the window, and where the next one goes.
    len: usize,
    next: usize,
    stuck: ObjectStuck,
    dropped: ObjectDropped,
}

impl ModeClassifier {
    /// A classifier with `params` (checked by
    /// [`ControllerParams::validate`](crate::ControllerParams::validate); a window longer than
    /// [`MAX_STUCK_WINDOW`] is cut to it here).
    #[must_use]
    pub fn new(params: ModeParams) -> Self {
        Self {
            params,
            reference: [0.0; 3],
            previous: [0.0; 3],
            window: [(Point3::origin(), 0.0); MAX_STUCK_WINDOW],
            len: 0,
            next: 0,
            stuck: ObjectStuck {
                iterations: 0,
                moved: 0.0,
                planned: 0.0,
            },
            dropped: ObjectDropped { side: 0, jump: 0.0 },
        }
    }

    /// The parameters.
    #[must_use]
    pub fn params(&self) -> &ModeParams {
        &self.params
    }

    /// Replaces the parameters (the window restarts).
    pub fn set_params(&mut self, params: ModeParams) {
        self.params = params;
        self.len = 0;
        self.next = 0;
    }

    /// A goal begins with T's sides `sides`: they are the reference, and the window is empty.
    pub fn begin(&mut self, sides: [f64; 3]) {
        self.reference = sides;
        self.previous = sides;
        self.len = 0;
        self.next = 0;
    }

    /// The mode of one iteration (see the type's docs).
    pub fn classify(&mut self, o: &ModeObservation) -> Mode {
        let (side, jump) = largest_change(&o.sides, &self.previous);
        self.previous = o.sides;
        // NaN (a degenerate observation the executor would not pass) counts as apart.
        if jump.is_nan() || jump > self.params.drop_jump {
            self.dropped = ObjectDropped { side, jump };
            self.reference = o.sides;
            self.len = 0;
            self.next = 0;
            return Mode::Drop;
        }
        let (_, drift) = largest_change(&o.sides, &self.reference);
        if drift > self.params.slip_drift {
            self.reference = o.sides;
            self.len = 0;
            self.next = 0;
            return Mode::Slip;
        }
        if o.largest_step.is_nan() || o.largest_step < self.params.stuck_min_step {
            self.len = 0;
            self.next = 0;
            return Mode::Normal;
        }
        let k = self.params.stuck_window.clamp(1, MAX_STUCK_WINDOW);
        self.window[self.next] = (o.before, o.planned.max(0.0));
        self.next = (self.next + 1) % k;
        self.len = (self.len + 1).min(k);
        if self.len < k {
            return Mode::Normal;
        }
        // Full: `next` is the oldest step.
        let oldest = self.window[self.next].0;
        let planned: f64 = self.window[..k].iter().map(|(_, p)| p).sum();
        let moved = (o.after - oldest).norm();
        if planned > 0.0 && moved < self.params.stuck_fraction * planned {
            self.stuck = ObjectStuck {
                iterations: k,
                moved,
                planned,
            };
            Mode::Stuck
        } else {
            Mode::Normal
        }
    }

    /// The evidence of the last [`Mode::Stuck`].
    #[must_use]
    pub fn stuck(&self) -> ObjectStuck {
        self.stuck
    }

    /// The evidence of the last [`Mode::Drop`].
    #[must_use]
    pub fn dropped(&self) -> ObjectDropped {
        self.dropped
    }
}

/// The side whose length differs most between `a` and `b`, and by how much (NaN wins).
fn largest_change(a: &[f64; 3], b: &[f64; 3]) -> (usize, f64) {
    let mut best = (0, 0.0);
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        let d = (x - y).abs();
        if d.is_nan() {
            return (k, d);
        }
        if d > best.1 {
            best = (k, d);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: [f64; 3] = [0.075, 0.080, 0.078];

    fn step(sides: [f64; 3], from: f64, to: f64, planned: f64, largest: f64) -> ModeObservation {
        ModeObservation {
            sides,
            before: Point3::new(from, 0.0, 0.15),
            after: Point3::new(to, 0.0, 0.15),
            planned,
            largest_step: largest,
        }
    }

    #[test]
    fn normal_steps_with_tracker_noise_stay_normal() {
        let mut c = ModeClassifier::new(ModeParams::new());
        c.begin(T);
        // ±0.8 mm on the sides (twice the noise of a side's difference at σ = 0.2 mm), the POM
        // moving as planned.
        for i in 0..100 {
            let n = if i % 2 == 0 { 8e-4 } else { -8e-4 };
            let sides = [T[0] + n, T[1] - n, T[2]];
            let x = i as f64 * 1e-3;
            assert_eq!(
                c.classify(&step(sides, x, x + 1e-3, 1e-3, 0.05)),
                Mode::Normal,
                "{i}"
            );
        }
    }

    #[test]
    fn a_drifting_triangle_is_one_slip_then_watched_from_where_it_slid() {
        let mut c = ModeClassifier::new(ModeParams::new());
        c.begin(T);
        let mut modes = Vec::new();
        // T's side 1 drifts 0.6 mm per iteration (slow sliding): a slip each time more than
        // 2 mm gather (2.4 mm after four iterations).
        for i in 1..=10 {
            let sides = [T[0], T[1] + 6e-4 * f64::from(i), T[2]];
            modes.push(c.classify(&step(sides, 0.0, 1e-3, 1e-3, 0.05)));
        }
        let slips: Vec<usize> = (0..10).filter(|&i| modes[i] == Mode::Slip).collect();
        assert_eq!(slips, vec![3, 7], "{modes:?}");
    }

    #[test]
    fn contacts_apart_are_a_drop_with_the_side_and_the_jump() {
        let mut c = ModeClassifier::new(ModeParams::new());
        c.begin(T);
        assert_eq!(c.classify(&step(T, 0.0, 1e-3, 1e-3, 0.05)), Mode::Normal);
        let apart = [T[0], T[1], T[2] + 0.012];
        assert_eq!(c.classify(&step(apart, 0.0, 1e-3, 1e-3, 0.05)), Mode::Drop);
        let d = c.dropped();
        assert_eq!(d.side, 2);
        assert!((d.jump - 0.012).abs() < 1e-12, "{d:?}");
        // NaN sides (nothing the executor passes, but a caller may) are apart too.
        assert_eq!(
            c.classify(&step([f64::NAN, T[1], T[2]], 0.0, 0.0, 1e-3, 0.05)),
            Mode::Drop
        );
    }

    #[test]
    fn no_motion_despite_steps_is_stuck_after_the_window_and_small_steps_do_not_count() {
        let params = ModeParams::new().stuck(0.2, 5);
        let mut c = ModeClassifier::new(params);
        c.begin(T);
        // The POM creeps 0.1 mm per step planned at 1 mm: stuck from the fifth step on.
        let modes: Vec<Mode> = (0..8)
            .map(|i| {
                let x = f64::from(i) * 1e-4;
                c.classify(&step(T, x, x + 1e-4, 1e-3, 0.05))
            })
            .collect();
        assert_eq!(&modes[..4], &[Mode::Normal; 4]);
        assert_eq!(&modes[4..], &[Mode::Stuck; 4]);
        let s = c.stuck();
        assert_eq!(s.iterations, 5);
        assert!(
            (s.moved - 5e-4).abs() < 1e-12 && (s.planned - 5e-3).abs() < 1e-12,
            "{s:?}"
        );
        // A step below one encoder tick restarts the window.
        assert_eq!(c.classify(&step(T, 0.0, 0.0, 1e-3, 1e-3)), Mode::Normal);
        for _ in 0..4 {
            assert_eq!(c.classify(&step(T, 0.0, 0.0, 1e-3, 0.05)), Mode::Normal);
        }
        assert_eq!(c.classify(&step(T, 0.0, 0.0, 1e-3, 0.05)), Mode::Stuck);
        // Half the planned motion (a map at half the plant's gain) is not stuck.
        c.begin(T);
        for i in 0..20 {
            let x = f64::from(i) * 5e-4;
            assert_eq!(c.classify(&step(T, x, x + 5e-4, 1e-3, 0.05)), Mode::Normal);
        }
    }

    #[test]
    fn counts_add_up_and_bad_parameters_are_named() {
        let mut n = ModeCounts::default();
        for m in [Mode::Normal, Mode::Slip, Mode::Slip, Mode::Drop] {
            n.add(m);
        }
        let mut all = n;
        all.merge(&n);
        assert_eq!((all.normal, all.slip, all.stuck, all.drop), (2, 4, 0, 2));
        assert_eq!(all.total(), 8);
        let json = serde_json::to_string(&Mode::Stuck).expect("serialises");
        assert_eq!(json, r#""stuck""#);
        for m in Mode::ALL {
            assert_eq!(serde_json::to_string(&m).expect("ok"), format!("\"{m}\""));
        }
        let p = ModeParams::new();
        assert_eq!(p.check(), None);
        assert_eq!(
            p.slip_drift(0.0).check().map(|c| c.0),
            Some("modes.slip_drift")
        );
        assert_eq!(
            p.drop_jump(1e-3).check().map(|c| c.0),
            Some("modes.drop_jump")
        );
        assert_eq!(
            p.stuck(1.5, 5).check().map(|c| c.0),
            Some("modes.stuck_fraction")
        );
        assert_eq!(
            p.stuck(0.2, 0).check().map(|c| c.0),
            Some("modes.stuck_window")
        );
        assert_eq!(
            p.stuck(0.2, 129).check().map(|c| c.0),
            Some("modes.stuck_window")
        );
        assert_eq!(
            p.stuck_min_step(f64::NAN).check().map(|c| c.0),
            Some("modes.stuck_min_step")
        );
        // Parameters written without the field read as the defaults.
        let back: ModeParams = serde_json::from_str(r#"{"react": true}"#).expect("reads");
        assert_eq!(back, ModeParams::new().react(true));
    }
}
