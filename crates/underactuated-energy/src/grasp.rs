//! The grasp state: an equilibrium of the hand holding an object at three contacts, and the step
//! Δa → new equilibrium → new grasp frame → Ẋ.

use std::sync::Arc;

use grasp_frame::{ContactTriangle, GraspFrame, Twist};
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{EnergyError, Result};
use crate::model::HandModel;
use crate::rule::ValidityRule;
use crate::solver::{Equilibrium, SolveOptions, Solver, Workspace, solve_with};
use crate::validity::{ValidityParams, ValidityReport, multipliers, report};

/// The solver options, validity thresholds and validity rule a grasp uses for its steps.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct GraspSettings {
    /// Options of every equilibrium solve (the rule decides their joint stops).
    pub solve: SolveOptions,
    /// Thresholds of every validity check.
    pub validity: ValidityParams,
    /// Which checks apply when a grasp is formed and after each step, and whether the joints
    /// stop at their limits (default: [`ValidityRule::physical`]).
    #[serde(default)]
    pub rule: ValidityRule,
}

impl GraspSettings {
    /// The default solver options and thresholds under `rule`.
    #[must_use]
    pub fn with_rule(rule: ValidityRule) -> Self {
        Self {
            rule,
            ..Self::default()
        }
    }

    /// The options of every solve of a grasp: [`GraspSettings::solve`] with the rule's joint
    /// stops.
    #[must_use]
    pub fn solve_options(&self) -> SolveOptions {
        self.solve.joint_stops(self.rule.joint_stops())
    }
}

/// A valid grasp: the hand `model` at equilibrium q* (Eq. 9) holding an object with contact
/// triangle T at actuation a, with its multipliers, contacts, grasp frame X (Eq. 7) and validity.
///
/// A `Grasp` is only ever constructed valid; [`Grasp::step`] returns a new one or a typed error.
/// What solves an equilibrium takes the caller's [`Solver`] (its buffers; one per thread).
#[derive(Debug, Clone)]
pub struct Grasp {
    pub(crate) model: Arc<HandModel>,
    pub(crate) triangle: ContactTriangle,
    pub(crate) actuation: [f64; 3],
    pub(crate) equilibrium: Equilibrium,
    pub(crate) contacts: [Point3<f64>; 3],
    pub(crate) frame: GraspFrame,
    pub(crate) validity: ValidityReport,
    pub(crate) settings: GraspSettings,
    /// The contact normals in grasp-frame coordinates: with object normals the object's (fixed in
    /// the object, set when the grasp is formed), otherwise the fingertips'.
    pub(crate) object_normals: [Vector3<f64>; 3],
}

impl Grasp {
    /// Forms a grasp: solves for the equilibrium at actuation `a` and triangle `triangle` from
    /// the joint angles `start`, checks it under the rule's checks for a grasp being formed, and
    /// builds the grasp.
    ///
    /// # Errors
    /// The solver's errors ([`Solver::solve`]) and [`EnergyError::InvalidGrasp`].
    pub fn form(
        model: impl Into<Arc<HandModel>>,
        triangle: ContactTriangle,
        a: [f64; 3],
        start: &[f64],
        settings: GraspSettings,
        solver: &mut Solver,
    ) -> Result<Self> {
        let model = model.into();
        settings.validity.validate()?;
        let t = triangle.sides();
        let opts = settings.solve_options();
        let eq = solve_with(&model, &a, &t, start, &opts, &mut solver.ws, None)?;
        Self::finish(model, triangle, a, eq, settings, None, &mut solver.ws)
    }

    /// Checks an equilibrium and builds the grasp. `object_normals` are the contact normals in
    /// grasp-frame coordinates carried from the previous grasp (used with object normals); `None`
    /// for a newly formed grasp, whose normals are then set from the fingertips'. The checks are
    /// the rule's for a grasp being formed (`None`) or reached by a step.
    pub(crate) fn finish(
        model: Arc<HandModel>,
        triangle: ContactTriangle,
        a: [f64; 3],
        eq: Equilibrium,
        settings: GraspSettings,
        object_normals: Option<[Vector3<f64>; 3]>,
        ws: &mut Workspace,
    ) -> Result<Self> {
        let t = triangle.sides();
        let checks = settings.rule.checks(object_normals.is_none());
        let mu = multipliers(&model, &eq);
        // The reduced Hessian is only needed when the constraints leave freedom.
        let free = eq
            .bounds
            .iter()
            .filter(|b| **b == crate::solver::BoundState::Free)
            .count();
        let needs_hessian = free > mu.len();
        let contacts = model.contacts(&eq.joint_angles)?;
        let frame = GraspFrame::from_contacts(contacts[0], contacts[1], contacts[2])?;
        let rotation = frame.rotation();
        let normals;
        let validity = {
            ws.ev.eval(
                &model,
                &eq.joint_angles,
                &a,
                &t,
                &eq.taut,
                needs_hessian.then_some(&mu[..]),
            );
            let tips = [0, 1, 2].map(|i| ws.ev.kin[i].normal);
            normals = match object_normals {
                Some(n) if model.object_normals() => n,
                // A newly formed grasp (or fingertip normals): the fingertips' normals, projected
                // onto the contact plane (the grasp frame's x–y plane) for object normals.
                _ => tips.map(|v| {
                    let mut local = rotation.inverse() * v;
                    if model.object_normals() {
                        local.z = 0.0;
                        let norm = local.norm();
                        if norm > 1e-9 {
                            local /= norm;
                        } else {
                            local = rotation.inverse() * v;
                        }
                    }
                    local
                }),
            };
            if model.object_normals() {
                let palm = normals.map(|v| rotation * v);
                report(&eq, &ws.ev, &mu, &settings.validity, Some(&palm), checks)
            } else {
                report(&eq, &ws.ev, &mu, &settings.validity, None, checks)
            }
        };
        let validity = validity.into_result()?;
        Ok(Self {
            model,
            triangle,
            actuation: a,
            equilibrium: eq,
            contacts,
            frame,
            validity,
            settings,
            object_normals: normals,
        })
    }

    /// Applies the actuation step `delta_a` (rad per actuator): solves for the new equilibrium
    /// warm-started from this one, checks it under the rule's per-step checks, and returns the
    /// new grasp with the grasp frame's motion Ẋ = [`Twist::between`] the old and new frames.
    /// This grasp is unchanged whatever happens.
    ///
    /// # Errors
    /// [`EnergyError::NonFinite`] for a step that is not finite,
    /// [`EnergyError::ActuationOutOfRange`] beyond the actuator limits, and — when the grasp is
    /// lost — the solver's errors or [`EnergyError::InvalidGrasp`].
    pub fn step(&self, delta_a: &[f64; 3], solver: &mut Solver) -> Result<(Self, Twist)> {
        if !delta_a.iter().all(|v| v.is_finite()) {
            return Err(EnergyError::NonFinite {
                what: "actuation step",
            });
        }
        let a = [0, 1, 2].map(|i| self.actuation[i] + delta_a[i]);
        let limits = self.model.actuator_limits();
        for i in 0..3 {
            let (min, max) = limits[i];
            if !(a[i] >= min && a[i] <= max) {
                return Err(EnergyError::ActuationOutOfRange {
                    actuator: i,
                    value: a[i],
                    min,
                    max,
                });
            }
        }
        let t = self.triangle.sides();
        let eq = solve_with(
            &self.model,
            &a,
            &t,
            &self.equilibrium.joint_angles,
            &self.settings.solve_options(),
            &mut solver.ws,
            Some((&self.equilibrium.tensions, &self.equilibrium.contact_forces)),
        )?;
        let next = Self::finish(
            Arc::clone(&self.model),
            self.triangle,
            a,
            eq,
            self.settings,
            Some(self.object_normals),
            &mut solver.ws,
        )?;
        let twist = Twist::between(self.frame.pose(), next.frame.pose());
        Ok((next, twist))
    }

    /// Re-forms this grasp on `model` (this hand with its contacts elsewhere on the fingertips,
    /// or the same hand) and `triangle` at actuation `a`: solves for the equilibrium from this
    /// grasp's joint angles, carries its contact normals in grasp-frame coordinates (with object
    /// normals they stay the object's) and checks it under the rule's per-step checks, as
    /// [`Grasp::step`] does. This is what a contact that rolled or slid over the object gives: not
    /// a newly formed grasp, whose normals would be set from the fingertips again.
    ///
    /// # Errors
    /// [`EnergyError::NonFinite`] for an actuation that is not finite, the solver's errors
    /// (a model with another number of joints among them) and [`EnergyError::InvalidGrasp`].
    pub fn reform(
        &self,
        model: impl Into<Arc<HandModel>>,
        triangle: ContactTriangle,
        a: [f64; 3],
        solver: &mut Solver,
    ) -> Result<Self> {
        if !a.iter().all(|v| v.is_finite()) {
            return Err(EnergyError::NonFinite { what: "actuation" });
        }
        let model = model.into();
        model.check_q(&self.equilibrium.joint_angles)?;
        let eq = solve_with(
            &model,
            &a,
            &triangle.sides(),
            &self.equilibrium.joint_angles,
            &self.settings.solve_options(),
            &mut solver.ws,
            Some((&self.equilibrium.tensions, &self.equilibrium.contact_forces)),
        )?;
        Self::finish(
            model,
            triangle,
            a,
            eq,
            self.settings,
            Some(self.object_normals),
            &mut solver.ws,
        )
    }

    /// The hand model.
    #[must_use]
    pub fn model(&self) -> &HandModel {
        &self.model
    }

    /// The shared hand model.
    #[must_use]
    pub fn model_arc(&self) -> &Arc<HandModel> {
        &self.model
    }

    /// The contacts p1, p2, p3 in the palm frame, m.
    #[must_use]
    pub fn contacts(&self) -> [Point3<f64>; 3] {
        self.contacts
    }

    /// The grasp frame X (Eq. 7).
    #[must_use]
    pub fn frame(&self) -> GraspFrame {
        self.frame
    }

    /// The contact triangle T (constant along a grasp's steps).
    #[must_use]
    pub fn triangle(&self) -> ContactTriangle {
        self.triangle
    }

    /// The actuator positions a, rad of actuator rotation.
    #[must_use]
    pub fn actuation(&self) -> [f64; 3] {
        self.actuation
    }

    /// The actuator ranges `[(min, max); 3]` that the joint limits allow, rad.
    #[must_use]
    pub fn actuator_limits(&self) -> [(f64, f64); 3] {
        self.model.actuator_limits()
    }

    /// q*, rad.
    #[must_use]
    pub fn joint_angles(&self) -> &[f64] {
        &self.equilibrium.joint_angles
    }

    /// The equilibrium with its multipliers, iterations and residuals.
    #[must_use]
    pub fn equilibrium(&self) -> &Equilibrium {
        &self.equilibrium
    }

    /// The validity check's quantities (always valid for a constructed grasp).
    #[must_use]
    pub fn validity(&self) -> &ValidityReport {
        &self.validity
    }

    /// The contact normals the validity check uses, palm frame: with object normals
    /// ([`crate::HandSpec::object_normals`]) the object's, which were the fingertips' normals
    /// projected onto the contact plane when the grasp was formed and turn with the grasp frame;
    /// otherwise the fingertips' normals at the contacts.
    #[must_use]
    pub fn contact_normals(&self) -> [Vector3<f64>; 3] {
        let r = self.frame.rotation();
        self.object_normals.map(|v| r * v)
    }

    /// [`Grasp::contact_normals`] in grasp-frame coordinates (constant along the steps of a grasp
    /// with object normals).
    #[must_use]
    pub fn contact_normals_in_frame(&self) -> [Vector3<f64>; 3] {
        self.object_normals
    }

    /// The settings used for steps.
    #[must_use]
    pub fn settings(&self) -> &GraspSettings {
        &self.settings
    }

    /// The same grasp with other settings for its later steps.
    #[must_use]
    pub fn with_settings(mut self, settings: GraspSettings) -> Self {
        self.settings = settings;
        self
    }
}
