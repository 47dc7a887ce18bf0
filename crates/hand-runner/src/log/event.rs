//! The log's events: a typed enum in the code, `{"t", "what", "detail"}` on the wire (the shape
//! version 1 wrote, so old logs read into the same variants).

use serde::de::Error as _;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::Goal;

/// Something that happened outside an iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Seconds since the start.
    pub t: f64,
    /// What happened.
    pub event: RunEvent,
}

/// The grasp as it was formed: the `grasp_formed` event, and what a dry run returns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FormedGrasp {
    /// The contact triangle T's sides, m.
    pub triangle: [f64; 3],
    /// The grasp frame X: origin, m, and rotation vector, rad (palm frame).
    pub x: [f64; 6],
    /// The POM, palm frame, m.
    pub pom: [f64; 3],
}

/// What an [`Event`] says. On the wire `what` is the variant's name in snake case and `detail`
/// its data (`null` for none).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum RunEvent {
    /// The hand started: each servo's status, as the hand reports it (`startup`).
    Startup(serde_json::Value),
    /// The tendons reached the home pose (`homed`).
    Homed,
    /// The grasp was formed and checked (`grasp_formed`).
    GraspFormed(FormedGrasp),
    /// The task's goals, relative to the POM seen at the formed grasp (`goals`).
    Goals(Vec<Goal>),
    /// The operator was asked for contact change `k` (`contact_change_requested`).
    ContactChangeRequested {
        /// The change, from 0.
        k: usize,
    },
    /// Contact change `k` was done: the POM's new height and the rest of the goals, moved to
    /// it (`contact_changed`).
    ContactChanged {
        /// The change, from 0.
        k: usize,
        /// The POM's height after the change, m.
        pom_z: f64,
        /// The goals from this one on, as moved.
        goals: Vec<Goal>,
    },
    /// A caller's own event ([`Runner::event`](crate::Runner::event)), or one this version
    /// does not know: its name and data, kept as they were.
    Other {
        /// The event's name.
        what: String,
        /// Its data.
        detail: serde_json::Value,
    },
}

impl RunEvent {
    /// The event's name on the wire.
    #[must_use]
    pub fn what(&self) -> &str {
        match self {
            Self::Startup(_) => "startup",
            Self::Homed => "homed",
            Self::GraspFormed(_) => "grasp_formed",
            Self::Goals(_) => "goals",
            Self::ContactChangeRequested { .. } => "contact_change_requested",
            Self::ContactChanged { .. } => "contact_changed",
            Self::Other { what, .. } => what,
        }
    }

    /// The names of the typed events, as the wire has them.
    pub const KNOWN: [&'static str; 6] = [
        "startup",
        "homed",
        "grasp_formed",
        "goals",
        "contact_change_requested",
        "contact_changed",
    ];
}

#[derive(Serialize, Deserialize)]
struct Wire {
    t: f64,
    what: String,
    #[serde(default)]
    detail: serde_json::Value,
}

#[derive(Serialize, Deserialize)]
struct K {
    k: usize,
}

#[derive(Serialize, Deserialize)]
struct Changed {
    k: usize,
    pom_z: f64,
    goals: Vec<Goal>,
}

impl Serialize for Event {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::Error as _;
        let detail = match &self.event {
            RunEvent::Startup(v) => Ok(v.clone()),
            RunEvent::Homed => Ok(serde_json::Value::Null),
            RunEvent::GraspFormed(g) => serde_json::to_value(g),
            RunEvent::Goals(g) => serde_json::to_value(g),
            RunEvent::ContactChangeRequested { k } => serde_json::to_value(K { k: *k }),
            RunEvent::ContactChanged { k, pom_z, goals } => serde_json::to_value(Changed {
                k: *k,
                pom_z: *pom_z,
                goals: goals.clone(),
            }),
            RunEvent::Other { detail, .. } => Ok(detail.clone()),
        }
        .map_err(S::Error::custom)?;
        Wire {
            t: self.t,
            what: self.event.what().to_owned(),
            detail,
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for Event {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let w = Wire::deserialize(d)?;
        let bad = |e: serde_json::Error| D::Error::custom(format!("event {:?}: {e}", w.what));
        let event = match w.what.as_str() {
            "startup" => RunEvent::Startup(w.detail),
            "homed" => RunEvent::Homed,
            "grasp_formed" => RunEvent::GraspFormed(serde_json::from_value(w.detail).map_err(bad)?),
            "goals" => RunEvent::Goals(serde_json::from_value(w.detail).map_err(bad)?),
            "contact_change_requested" => {
                let K { k } = serde_json::from_value(w.detail).map_err(bad)?;
                RunEvent::ContactChangeRequested { k }
            }
            "contact_changed" => {
                let Changed { k, pom_z, goals } = serde_json::from_value(w.detail).map_err(bad)?;
                RunEvent::ContactChanged { k, pom_z, goals }
            }
            _ => RunEvent::Other {
                what: w.what,
                detail: w.detail,
            },
        };
        Ok(Self { t: w.t, event })
    }
}
