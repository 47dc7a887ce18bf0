//! [`LearnedOrExact`]: the learned map or a simulation's exact map, as one [`TransitionMap`].

use std::borrow::Borrow;

use grasp_frame::{ContactTriangle, GraspFrame, Twist};

use crate::learned::{LearnedMap, LearnedMapError};
use crate::map::TransitionMap;
use crate::sim::{ExactMap, SimError};

/// The map that closes the loop when a caller chooses between the paper's learned map and the
/// energy model's exact map of a simulated plant (an oracle) at run time: the experiments, the
/// command line's `--controller learned|model`, the Python `PomController`. Each query goes to the
/// chosen map; its error says which one failed.
///
/// `L` is how the learned map is held: `&LearnedMap` to borrow it, `Arc<LearnedMap>` to share
/// it, `LearnedMap` to own it.
///
/// # Example
///
/// ```
/// use std::sync::Arc;
/// use grasp_frame::{ContactTriangle, Twist};
/// use nalgebra::Vector3;
/// use pom_control::sim::{ExactMap, Simulation};
/// use pom_control::{LearnedMap, LearnedOrExact, TransitionMap};
/// use underactuated_energy::{Grasp, GraspSettings, HandModel};
///
/// /// The learned map when there is one, else the exact map of the simulated plant.
/// fn choose(learned: Option<Arc<LearnedMap>>, sim: &Simulation) -> LearnedOrExact<Arc<LearnedMap>> {
///     match learned {
///         Some(m) => LearnedOrExact::Learned(m),
///         None => LearnedOrExact::Exact(Box::new(ExactMap::new(sim.sim.clone()))),
///     }
/// }
///
/// let triangle = ContactTriangle::from_sides(0.073, 0.052, 0.073)?;
/// let grasp = Grasp::for_triangle(HandModel::model_o(), &triangle, GraspSettings::default())?;
/// let sim = Simulation::new(grasp, 0.05)?;
/// let map = choose(None, &sim);
/// let x = sim.sim.borrow().grasp.frame();
/// let step = Twist::new(Vector3::new(1e-4, 0.0, 0.0), Vector3::zeros());
/// let mut a = [0.0; 3];
/// map.actuation(&x, &step, &triangle, &mut a)?;
/// assert_eq!(map.actuators(), 3);
/// assert!(a.iter().all(|v| v.is_finite()) && a.iter().any(|v| *v != 0.0));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub enum LearnedOrExact<L> {
    /// The learned forest map (the paper's).
    Learned(L),
    /// The energy model's exact map of the simulated plant.
    Exact(Box<ExactMap>),
}

/// Why a [`LearnedOrExact`] query failed: the chosen map's own error.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LearnedOrExactError {
    /// The learned map could not answer.
    #[error(transparent)]
    Learned(#[from] LearnedMapError),
    /// The exact map could not be evaluated.
    #[error(transparent)]
    Exact(#[from] SimError),
}

impl<L: Borrow<LearnedMap>> TransitionMap for LearnedOrExact<L> {
    type Error = LearnedOrExactError;

    fn actuators(&self) -> usize {
        match self {
            Self::Learned(m) => m.borrow().actuators(),
            Self::Exact(m) => m.actuators(),
        }
    }

    fn actuation(
        &self,
        grasp: &GraspFrame,
        step: &Twist,
        triangle: &ContactTriangle,
        out: &mut [f64],
    ) -> Result<(), LearnedOrExactError> {
        match self {
            Self::Learned(m) => Ok(m.borrow().actuation(grasp, step, triangle, out)?),
            Self::Exact(m) => Ok(m.actuation(grasp, step, triangle, out)?),
        }
    }
}
