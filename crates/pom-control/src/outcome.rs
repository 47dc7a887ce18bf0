//! What Alg. 1 returns: [`Outcome`], its [`Termination`] and the [`Failure`] behind a failed one.

use std::error::Error;
use std::fmt;
use std::sync::Arc;

/// The error that ended a run: the user's own `Hand`, `Tracker` or `TransitionMap` error (or
/// `grasp_frame`'s, for a degenerate observation), kept as it was raised.
///
/// Match on your own error with [`Failure::downcast_ref`]:
///
/// ```
/// # use pom_control::Failure;
/// #[derive(Debug, thiserror::Error)]
/// #[error("servo {id} overheated")]
/// struct Overheat { id: u8 }
///
/// let failure = Failure::new(Overheat { id: 2 });
/// assert_eq!(failure.downcast_ref::<Overheat>().map(|e| e.id), Some(2));
/// assert_eq!(failure.to_string(), "servo 2 overheated");
/// ```
///
/// A `Failure` is shared (cloning it clones a pointer). Two failures are equal when their
/// messages are. It serialises as its message; one read back from JSON holds that message only
/// (its type is gone, so `downcast_ref` finds nothing).
#[derive(Clone)]
pub struct Failure(Arc<dyn Error + Send + Sync + 'static>);

impl Failure {
    /// Wraps an error.
    pub fn new<E: Error + Send + Sync + 'static>(error: E) -> Self {
        Self(Arc::new(error))
    }

    /// The error, if it is an `E`.
    #[must_use]
    pub fn downcast_ref<E: Error + 'static>(&self) -> Option<&E> {
        self.0.downcast_ref::<E>()
    }

    /// The error itself.
    #[must_use]
    pub fn error(&self) -> &(dyn Error + Send + Sync + 'static) {
        &*self.0
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&self.0, f)
    }
}

impl fmt::Debug for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(&self.0, f)
    }
}

impl Error for Failure {
    fn source(&self) -> Option<&(dyn Error + 'static)> {
        self.0.source()
    }
}

impl PartialEq for Failure {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0) || self.to_string() == other.to_string()
    }
}

impl Eq for Failure {}

/// A failure read back from its message.
#[derive(Debug)]
struct Message(String);

impl fmt::Display for Message {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl Error for Message {}

impl serde::Serialize for Failure {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for Failure {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let message = String::deserialize(d)?;
        Ok(Self::new(Message(message)))
    }
}

/// Why Alg. 1 stopped.
///
/// A failed run keeps the error that ended it as a [`Failure`]. `Display` gives a short label and
/// the error's message (`"hand fault: servo 2 overheated"`); [`Termination::label`] the label
/// alone.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum Termination {
    /// ε < d: the POM reached the goal.
    Reached,
    /// The iteration budget ran out.
    IterationLimit,
    /// The hand reported that the grasp was lost (its [`Hand::grasp_lost`](crate::Hand::grasp_lost)
    /// said so of its error).
    GraspLost(Failure),
    /// The tracker failed more than `tracker_retries` times in a row (its last error), or saw a
    /// degenerate grasp (`grasp_frame::GraspError`).
    TrackerFailure(Failure),
    /// The hand faulted.
    HandFault(Failure),
    /// The transition map could not answer.
    MapFailure(Failure),
    /// The caller's observer asked to stop ([`Flow::Stop`](crate::Flow::Stop) from
    /// [`Observe`](crate::Observe)): a Ctrl-C, a deadline, a log that cannot be written. Nothing
    /// was sent to the hand after the stop; the outcome's `iterations` says how far the goal got.
    Interrupted,
    /// The planner found no way on from here to the goal
    /// ([`Plan::Unreachable`](crate::Plan::Unreachable)); nothing was sent that iteration. The
    /// grasp is intact, so a waypoint sequence goes on to the next goal.
    Unreachable {
        /// Why, as the planner said it (its own type, for [`Failure::downcast_ref`]).
        reason: Failure,
    },
    /// The planner itself failed (its own error, not the map's, which is
    /// [`Termination::MapFailure`]).
    PlannerFailure(Failure),
    /// The contacts came apart ([`Mode::Drop`](crate::Mode::Drop), with
    /// [`ModeParams::react`](crate::ModeParams::react)): nothing more was sent, and a waypoint
    /// sequence stops so that the caller can stop the hand safely.
    Dropped {
        /// The evidence ([`ObjectDropped`](crate::ObjectDropped), for
        /// [`Failure::downcast_ref`]).
        reason: Failure,
    },
}

impl Termination {
    /// A short, stable label: `reached`, `iteration limit`, `grasp lost`, `tracker failure`,
    /// `hand fault`, `map failure`, `interrupted`, `unreachable`, `planner failure` or `dropped`.
    #[must_use]
    pub fn label(&self) -> &'static str {
        self.kind().label()
    }

    /// The termination's kind, without the error it keeps: what a log records and a reader
    /// matches on.
    #[must_use]
    pub fn kind(&self) -> TerminationKind {
        match self {
            Self::Reached => TerminationKind::Reached,
            Self::IterationLimit => TerminationKind::IterationLimit,
            Self::GraspLost(_) => TerminationKind::GraspLost,
            Self::TrackerFailure(_) => TerminationKind::TrackerFailure,
            Self::HandFault(_) => TerminationKind::HandFault,
            Self::MapFailure(_) => TerminationKind::MapFailure,
            Self::Interrupted => TerminationKind::Interrupted,
            Self::Unreachable { .. } => TerminationKind::Unreachable,
            Self::PlannerFailure(_) => TerminationKind::PlannerFailure,
            Self::Dropped { .. } => TerminationKind::Dropped,
        }
    }

    /// The error behind a failed run, the reason for an unreachable goal or the evidence of a
    /// drop (`None` for
    /// [`Termination::Reached`], [`Termination::IterationLimit`] and
    /// [`Termination::Interrupted`]).
    #[must_use]
    pub fn failure(&self) -> Option<&Failure> {
        match self {
            Self::Reached | Self::IterationLimit | Self::Interrupted => None,
            Self::GraspLost(f)
            | Self::TrackerFailure(f)
            | Self::HandFault(f)
            | Self::MapFailure(f)
            | Self::Unreachable { reason: f }
            | Self::PlannerFailure(f)
            | Self::Dropped { reason: f } => Some(f),
        }
    }

    /// Whether a waypoint sequence may go on after this: the paper's rule in
    /// [`PomController::run_waypoints`](crate::PomController::run_waypoints) — reached, or out of
    /// iterations — and an unreachable goal (the hand still holds the object where the last
    /// iteration left it). Not after an interruption or any failure.
    #[must_use]
    pub fn may_continue(&self) -> bool {
        self.kind().may_continue()
    }
}

impl fmt::Display for Termination {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.failure() {
            None => f.write_str(self.label()),
            Some(e) => write!(f, "{}: {e}", self.label()),
        }
    }
}

/// The executor's reason for [`Termination::Unreachable`] when no-progress detection
/// ([`Stall`](crate::Stall)) ends a goal: ε has not come down by the window's `min_progress` in
/// `iterations` iterations.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("no progress in {iterations} iterations: ε {now} m, best {best} m")]
pub struct NoProgress {
    /// Iterations since ε last came down by `min_progress`.
    pub iterations: usize,
    /// The least ε of the goal, m.
    pub best: f64,
    /// ε at the end, m.
    pub now: f64,
}

/// The result of driving the POM to one goal.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Outcome {
    /// ε: the final distance from the POM to the goal, m (the last one observed; infinite when
    /// nothing was observed).
    pub error: f64,
    /// Iterations used.
    pub iterations: usize,
    /// Why it stopped.
    pub termination: Termination,
    /// Length of the POM's path, m.
    pub traveled: f64,
    /// The goal's iterations by [`Mode`](crate::Mode) (iterations 1 on that were observed; an
    /// iteration that ended before its observation has none). Zero in outcomes serialised
    /// before the field existed.
    #[serde(default)]
    pub modes: crate::ModeCounts,
}

impl Outcome {
    /// Whether the goal was reached.
    #[must_use]
    pub fn reached(&self) -> bool {
        self.termination == Termination::Reached
    }
}

/// The kind of a [`Termination`], without the error it keeps ([`Termination::kind`]). It
/// serialises as its [`label`](TerminationKind::label) (`"reached"`, `"iteration limit"`, …), so
/// a log holds the same words the labels have always been.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum TerminationKind {
    /// [`Termination::Reached`].
    #[serde(rename = "reached")]
    Reached,
    /// [`Termination::IterationLimit`].
    #[serde(rename = "iteration limit")]
    IterationLimit,
    /// [`Termination::GraspLost`].
    #[serde(rename = "grasp lost")]
    GraspLost,
    /// [`Termination::TrackerFailure`].
    #[serde(rename = "tracker failure")]
    TrackerFailure,
    /// [`Termination::HandFault`].
    #[serde(rename = "hand fault")]
    HandFault,
    /// [`Termination::MapFailure`].
    #[serde(rename = "map failure")]
    MapFailure,
    /// [`Termination::Interrupted`].
    #[serde(rename = "interrupted")]
    Interrupted,
    /// [`Termination::Unreachable`].
    #[serde(rename = "unreachable")]
    Unreachable,
    /// [`Termination::PlannerFailure`].
    #[serde(rename = "planner failure")]
    PlannerFailure,
    /// [`Termination::Dropped`].
    #[serde(rename = "dropped")]
    Dropped,
}

impl TerminationKind {
    /// Every kind, in declaration order.
    pub const ALL: [Self; 10] = [
        Self::Reached,
        Self::IterationLimit,
        Self::GraspLost,
        Self::TrackerFailure,
        Self::HandFault,
        Self::MapFailure,
        Self::Interrupted,
        Self::Unreachable,
        Self::PlannerFailure,
        Self::Dropped,
    ];

    /// The short, stable label ([`Termination::label`]).
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Self::Reached => "reached",
            Self::IterationLimit => "iteration limit",
            Self::GraspLost => "grasp lost",
            Self::TrackerFailure => "tracker failure",
            Self::HandFault => "hand fault",
            Self::MapFailure => "map failure",
            Self::Interrupted => "interrupted",
            Self::Unreachable => "unreachable",
            Self::PlannerFailure => "planner failure",
            Self::Dropped => "dropped",
        }
    }

    /// Whether a waypoint sequence may go on after a termination of this kind
    /// ([`Termination::may_continue`]).
    #[must_use]
    pub fn may_continue(self) -> bool {
        matches!(
            self,
            Self::Reached | Self::IterationLimit | Self::Unreachable
        )
    }
}

impl std::fmt::Display for TerminationKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.label())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("bus: {0}")]
    struct Bus(#[source] std::io::Error);

    #[test]
    fn a_failure_keeps_the_users_error_and_its_chain() {
        let f = Failure::new(Bus(std::io::Error::other("port vanished")));
        let t = Termination::HandFault(f.clone());
        assert_eq!(t.to_string(), "hand fault: bus: port vanished");
        let bus = t.failure().and_then(Failure::downcast_ref::<Bus>);
        assert_eq!(
            bus.map(|b| b.0.to_string()).as_deref(),
            Some("port vanished")
        );
        assert!(f.downcast_ref::<std::io::Error>().is_none());
        // The chain goes on below the user's error, not through it twice.
        assert_eq!(
            f.source().map(ToString::to_string).as_deref(),
            Some("port vanished")
        );
    }

    #[test]
    fn terminations_round_trip_through_json_by_message() {
        let t = Termination::TrackerFailure(Failure::new(Bus(std::io::Error::other("x"))));
        let json = serde_json::to_string(&t).unwrap();
        assert_eq!(json, r#"{"TrackerFailure":"bus: x"}"#);
        let back: Termination = serde_json::from_str(&json).unwrap();
        assert_eq!(back, t);
        assert!(back.failure().unwrap().downcast_ref::<Bus>().is_none());
        let unreachable = Termination::Unreachable {
            reason: Failure::new(Bus(std::io::Error::other("outside the reachable set"))),
        };
        let json = serde_json::to_string(&unreachable).unwrap();
        assert_eq!(
            json,
            r#"{"Unreachable":{"reason":"bus: outside the reachable set"}}"#
        );
        assert_eq!(
            serde_json::from_str::<Termination>(&json).unwrap(),
            unreachable
        );
        assert_eq!(
            serde_json::to_string(&Termination::Interrupted).unwrap(),
            r#""Interrupted""#
        );
        let reached: Termination = serde_json::from_str(r#""Reached""#).unwrap();
        assert_eq!(reached, Termination::Reached);
        assert!(reached.may_continue() && !t.may_continue());
        assert!(unreachable.may_continue() && !Termination::Interrupted.may_continue());
    }

    #[test]
    fn the_new_kinds_have_labels_and_keep_their_reasons() {
        assert_eq!(Termination::Interrupted.to_string(), "interrupted");
        assert!(Termination::Interrupted.failure().is_none());
        let u = Termination::Unreachable {
            reason: Failure::new(Bus(std::io::Error::other("no feasible step"))),
        };
        assert_eq!(u.to_string(), "unreachable: bus: no feasible step");
        assert!(u.failure().and_then(Failure::downcast_ref::<Bus>).is_some());
        let p = Termination::PlannerFailure(Failure::new(Bus(std::io::Error::other("qp"))));
        assert_eq!((p.label(), p.may_continue()), ("planner failure", false));
    }
    #[test]
    fn a_kind_serialises_as_its_label_and_reads_back() {
        for k in TerminationKind::ALL {
            let json = serde_json::to_string(&k).unwrap();
            assert_eq!(json, format!("\"{}\"", k.label()));
            assert_eq!(serde_json::from_str::<TerminationKind>(&json).unwrap(), k);
        }
        let f = Failure::new(Bus(std::io::Error::other("x")));
        let all = [
            Termination::Reached,
            Termination::IterationLimit,
            Termination::GraspLost(f.clone()),
            Termination::TrackerFailure(f.clone()),
            Termination::HandFault(f.clone()),
            Termination::MapFailure(f.clone()),
            Termination::Interrupted,
            Termination::Unreachable { reason: f.clone() },
            Termination::PlannerFailure(f.clone()),
            Termination::Dropped { reason: f },
        ];
        for (t, k) in all.iter().zip(TerminationKind::ALL) {
            assert_eq!(t.kind(), k);
            assert_eq!(t.label(), k.label());
            assert_eq!(t.may_continue(), k.may_continue());
        }
        assert!(serde_json::from_str::<TerminationKind>("\"tracker\"").is_err());
    }
}
