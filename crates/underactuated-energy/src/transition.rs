//! The exact transition map ∂X/∂a by the implicit function theorem on the KKT system, and the
//! POM's ∂p/∂a.
//!
//! At an equilibrium F(q, μ; a) = [∇E − Jᵀμ; h(q, a)] = 0, so
//! `[W −Jᵀ; J 0] [∂q/∂a; ∂μ/∂a] = [−∂(∇E)/∂a; −∂h/∂a]`, with ∂c_i/∂a_i = −r_a,i for the rigid
//! tendons, 0 for the triangle, and ∂(∇E)_j/∂a_i = −k_t r_a,i r_j on the joints of a finger with an
//! elastic tendon (0 otherwise). The contacts move with v_i = J_i ∂q/∂a, and the grasp frame (Eq. 7) with
//! ġ_o = (v1 + v2 + v3)/3 and angular velocity ω = ½ Σ_k g_k × ġ_k — the first-order form of
//! DESIGN.md's twist (Δp, Δφ) per unit actuation.

use grasp_frame::PomTransform;
use nalgebra::{Matrix3, Matrix6x3, Vector3};

use crate::error::{EnergyError, Result};
use crate::grasp::Grasp;
use crate::solver::{BoundState, Row, Solver};
use crate::validity::multipliers;

impl Grasp {
    /// ∂q*/∂a: the joint velocities per unit actuation, one column of the hand's joint vector per
    /// actuator.
    ///
    /// # Errors
    /// [`EnergyError::Singular`] if the KKT matrix is singular (not for a valid grasp).
    pub fn joint_transition_map(&self, solver: &mut Solver) -> Result<Vec<[f64; 3]>> {
        let model = &self.model;
        let eq = &self.equilibrium;
        let t = self.triangle.sides();
        let mu = multipliers(model, eq);
        let ws = &mut solver.ws;
        {
            ws.ev.eval(
                model,
                &eq.joint_angles,
                &self.actuation,
                &t,
                &eq.taut,
                Some(&mu),
            );
            if !ws.factor_kkt(&eq.bounds) {
                return Err(EnergyError::Singular { iteration: 0 });
            }
            let n = ws.ev.n;
            let nf = ws.free.len();
            let m = ws.ev.rows.len();
            let mut out = vec![[0.0; 3]; n];
            for act in 0..3 {
                ws.rhs.clear();
                ws.rhs.resize(nf + m, 0.0);
                let fm = &model.fingers[act];
                for (r, row) in ws.ev.rows.iter().enumerate() {
                    if *row == Row::Tendon(act) {
                        ws.rhs[nf + r] = fm.actuator_radius;
                    }
                }
                // An elastic tendon: ∂(∇E)_j/∂a = −k_t r_a r_j on the finger's joints.
                if let Some(k) = fm.tendon_stiffness {
                    let off = model.finger_joints(act).start;
                    for (x, &j) in ws.free.iter().enumerate() {
                        if model.finger_joints(act).contains(&j) {
                            ws.rhs[x] = k * fm.actuator_radius * fm.joints[j - off].pulley_radius;
                        }
                    }
                }
                let mut rhs = std::mem::take(&mut ws.rhs);
                ws.lu.solve(&mut rhs, &mut ws.tmp);
                for (x, &j) in ws.free.iter().enumerate() {
                    out[j][act] = rhs[x];
                }
                ws.rhs = rhs;
            }
            debug_assert!(
                eq.bounds
                    .iter()
                    .enumerate()
                    .all(|(j, b)| *b != BoundState::Free || ws.free.contains(&j))
            );
            Ok(out)
        }
    }

    /// The contact velocities per unit actuation, `[actuator][contact]`, m/rad.
    fn contact_rates(&self, solver: &mut Solver) -> Result<[[Vector3<f64>; 3]; 3]> {
        let dq = self.joint_transition_map(solver)?;
        let mut out = [[Vector3::zeros(); 3]; 3];
        for i in 0..3 {
            let range = self.model.finger_joints(i);
            let angles = &self.equilibrium.joint_angles[range.clone()];
            let jac = self.model.fingers[i].jacobian(angles)?;
            for (act, rates) in out.iter_mut().enumerate() {
                let mut v = Vector3::zeros();
                for (c, j) in range.clone().enumerate() {
                    v += jac.column(c) * dq[j][act];
                }
                rates[i] = v;
            }
        }
        Ok(out)
    }

    /// The exact transition map ∂X/∂a (6 × 3): column i is the grasp frame's twist per unit
    /// actuation of actuator i, rows (Δp_x, Δp_y, Δp_z, Δφ_x, Δφ_y, Δφ_z) in the palm frame
    /// (m/rad, rad/rad) — DESIGN.md's twist convention.
    ///
    /// # Errors
    /// [`EnergyError::Singular`] if the KKT matrix is singular (not for a valid grasp).
    pub fn transition_map(&self, solver: &mut Solver) -> Result<Matrix6x3<f64>> {
        let rates = self.contact_rates(solver)?;
        let p = self.contacts;
        let mut out = Matrix6x3::zeros();
        for (act, v) in rates.iter().enumerate() {
            let (dgo, omega) = frame_rate(&p, v);
            out.fixed_view_mut::<3, 1>(0, act).copy_from(&dgo);
            out.fixed_view_mut::<3, 1>(3, act).copy_from(&omega);
        }
        Ok(out)
    }

    /// ∂p_POM/∂a (3 × 3, m/rad): how the POM position M = X·t moves per unit actuation — the
    /// quantity the learned map approximates.
    ///
    /// # Errors
    /// As [`Grasp::transition_map`].
    pub fn pom_transition_map(
        &self,
        pom: &PomTransform,
        solver: &mut Solver,
    ) -> Result<Matrix3<f64>> {
        let map = self.transition_map(solver)?;
        let lever = pom.pom_position(&self.frame) - self.frame.origin();
        let mut out = Matrix3::zeros();
        for act in 0..3 {
            let v = map.fixed_view::<3, 1>(0, act).into_owned();
            let w = map.fixed_view::<3, 1>(3, act).into_owned();
            out.set_column(act, &(v + w.cross(&lever)));
        }
        Ok(out)
    }
}

/// (ġ_o, ω) of the Eq. 7 frame of contacts `p` moving with velocities `v`.
fn frame_rate(
    p: &[nalgebra::Point3<f64>; 3],
    v: &[Vector3<f64>; 3],
) -> (Vector3<f64>, Vector3<f64>) {
    let dgo = (v[0] + v[1] + v[2]) / 3.0;
    let a = p[1] - p[0];
    let la = a.norm();
    let gx = a / la;
    let dgx = (v[1] - v[0] - gx * gx.dot(&(v[1] - v[0]))) / la;
    let b = p[2] - p[1];
    let nz = b.cross(&gx);
    let ln = nz.norm();
    let gz = nz / ln;
    let dn = (v[2] - v[1]).cross(&gx) + b.cross(&dgx);
    let dgz = (dn - gz * gz.dot(&dn)) / ln;
    let gy = gz.cross(&gx);
    let dgy = dgz.cross(&gx) + gz.cross(&dgx);
    let omega = (gx.cross(&dgx) + gy.cross(&dgy) + gz.cross(&dgz)) * 0.5;
    (dgo, omega)
}
