//! Linearised analysis of the flexible robot at a joint configuration (paper §2.1, Eq. 1 linearised about the
//! static equilibrium under gravity): TCP pose and gravity sag, 6×6 Cartesian compliance
//! C = J_x K_t⁻¹ J_xᵀ and stiffness C⁻¹ at the TCP (K_t = tangent stiffness of the free DOF including the
//! gravity-preload geometric stiffness, J_x = TCP Jacobian w.r.t. the free DOF), natural frequencies and modal
//! damping ratios (K_t φ = ω² M φ, ζ = φᵀDφ / (2ω φᵀMφ), proportional-damping approximation), the dominant
//! DOF of each mode (largest share of modal strain energy), static deflection under a TCP wrench, the mass matrix.

use nalgebra::{Cholesky, Matrix6, SMatrix, SymmetricEigen, Vector3, Vector6};
use serde::Serialize;

use super::data::FlexibleData;
use super::dynamics::{compute_tcp_jacobian, crba, forward_kinematics, set_state, tcp_pose};
use super::integrator::free_mass;
use super::model::{FlexibleModel, FreeMatrix, FreeVector, N_FREE};
use super::statics::{static_equilibrium, static_tangent, ActuatedMotion};
use crate::error::RobotError;
use crate::sim::Wrench;

/// One mode of the linearised model.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Mode {
    /// Undamped natural frequency (Hz).
    pub frequency_hz: f64,
    /// Modal damping ratio (−).
    pub damping_ratio: f64,
    /// Free DOF holding the largest share of the modal strain energy.
    pub dominant_dof: String,
    /// That share (0–1).
    pub dominant_energy_share: f64,
}

/// Static TCP deflection under a wrench (world frame), from the equilibrium under gravity.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Deflection {
    /// Applied force (N).
    pub force_n: [f64; 3],
    /// Applied moment about the TCP (N·m).
    pub moment_nm: [f64; 3],
    /// Linear prediction C·W, translation (m).
    pub translation_m: [f64; 3],
    /// Linear prediction C·W, rotation (rad).
    pub rotation_rad: [f64; 3],
    /// Full nonlinear static solution, translation (m).
    pub nonlinear_translation_m: [f64; 3],
}

/// Report of [`analyse`] (serialisable; the CLI prints it as a table or JSON).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FlexibleAnalysis {
    /// Actuated joint angles (deg).
    pub joint_deg: [f64; 6],
    /// Actual TCP position at the gravity equilibrium (m, world).
    pub tcp_position_m: [f64; 3],
    /// Actual TCP orientation, rotation matrix world_from_tcp (rows).
    pub tcp_rotation: [[f64; 3]; 3],
    /// TCP position of the undeformed (rigid) chain (m, world).
    pub rigid_tcp_position_m: [f64; 3],
    /// Gravity sag: actual − rigid TCP position (m).
    pub gravity_sag_m: [f64; 3],
    /// Whether the gravity-preload geometric stiffness is included in K_t (always true here).
    pub gravity_preload_included: bool,
    /// Cartesian stiffness at the TCP, order (x, y, z, rx, ry, rz) world; N/m, N/rad, N·m/m, N·m/rad.
    pub stiffness: [[f64; 6]; 6],
    /// Cartesian compliance at the TCP (inverse of `stiffness`).
    pub compliance: [[f64; 6]; 6],
    /// 1/C_ii for the world x, y, z directions (N/µm).
    pub translational_stiffness_n_per_um: [f64; 3],
    /// Modes sorted by frequency.
    pub modes: Vec<Mode>,
    /// Deflection under the requested wrench, if any.
    pub deflection: Option<Deflection>,
    /// Names of the free DOF (order of `mass_matrix`).
    pub free_dof_names: Vec<String>,
    /// Mass matrix of the free DOF (kg, kg·m, kg·m²).
    pub mass_matrix: Vec<Vec<f64>>,
}

/// The linearised model at a configuration: equilibrium, tangent stiffness, mass, TCP Jacobian.
#[derive(Debug, Clone)]
pub struct Linearisation {
    /// Equilibrium deformation under gravity.
    pub x_eq: FreeVector,
    /// Symmetrised tangent stiffness K_t.
    pub stiffness: FreeMatrix,
    /// Mass matrix M_xx.
    pub mass: FreeMatrix,
    /// TCP Jacobian w.r.t. the free DOF (rows v; ω, world).
    pub jacobian: SMatrix<f64, 6, N_FREE>,
}

fn arr3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn arr66(m: &Matrix6<f64>) -> [[f64; 6]; 6] {
    let mut a = [[0.0; 6]; 6];
    for (r, row) in a.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = m[(r, c)];
        }
    }
    a
}

fn singular(what: &str) -> RobotError {
    RobotError::Singular {
        pose: "analysis configuration".into(),
        reason: format!("{what} is not invertible"),
    }
}

/// Linearise about the static equilibrium under gravity at actuated angles `q` (rad).
pub fn linearise(
    model: &FlexibleModel,
    data: &mut FlexibleData,
    q: &Vector6<f64>,
) -> Result<Linearisation, RobotError> {
    let act = ActuatedMotion::at_rest(*q);
    let w0 = Wrench::default();
    let x_eq = static_equilibrium(model, data, &act, &w0, &FreeVector::zeros(), 1e-14, 50)?;
    let kt = static_tangent(model, data, &act, &x_eq, &w0);
    let kt = (kt + kt.transpose()) * 0.5;
    let z = FreeVector::zeros();
    set_state(
        model,
        data,
        q,
        &Vector6::zeros(),
        &Vector6::zeros(),
        &x_eq,
        &z,
        &z,
    );
    forward_kinematics(model, data);
    crba(model, data);
    compute_tcp_jacobian(model, data);
    let mass = free_mass(model, data);
    let jacobian =
        SMatrix::<f64, 6, N_FREE>::from_fn(|r, c| data.jacobian[(r, model.free_index[c])]);
    Ok(Linearisation {
        x_eq,
        stiffness: kt,
        mass,
        jacobian,
    })
}

impl Linearisation {
    /// Cartesian compliance at the TCP C = J_x K_t⁻¹ J_xᵀ (world; m/N, rad/N·m …).
    pub fn compliance(&self) -> Result<Matrix6<f64>, RobotError> {
        let ch = Cholesky::new(self.stiffness).ok_or_else(|| singular("tangent stiffness"))?;
        let kinv_jt = ch.solve(&self.jacobian.transpose());
        Ok(self.jacobian * kinv_jt)
    }
    /// Linear static TCP displacement (translation; rotation) under a wrench: C·(F; M).
    pub fn deflection(&self, w: &Wrench) -> Result<Vector6<f64>, RobotError> {
        let mut f = Vector6::zeros();
        f.fixed_rows_mut::<3>(0).copy_from(&w.force);
        f.fixed_rows_mut::<3>(3).copy_from(&w.moment);
        Ok(self.compliance()? * f)
    }
    /// Undamped natural frequencies (rad/s, ascending) and mass-normalised mode shapes (columns).
    pub fn modes(&self) -> Result<(FreeVector, FreeMatrix), RobotError> {
        let l = Cholesky::new(self.mass).ok_or_else(|| singular("mass matrix"))?;
        let lm = l.l();
        let linv = lm.try_inverse().ok_or_else(|| singular("mass factor"))?;
        let a = linv * self.stiffness * linv.transpose();
        let a = (a + a.transpose()) * 0.5;
        let eig = SymmetricEigen::new(a);
        let mut idx: Vec<usize> = (0..N_FREE).collect();
        idx.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
        let mut w = FreeVector::zeros();
        let mut phi = FreeMatrix::zeros();
        for (k, &i) in idx.iter().enumerate() {
            w[k] = eig.eigenvalues[i].max(0.0).sqrt();
            phi.set_column(k, &(linv.transpose() * eig.eigenvectors.column(i)));
        }
        Ok((w, phi))
    }
}

/// Analyse the model at the TCP pose `world_from_tcp` (undeformed chain), joints by the IK nearest `q_ref` (rad).
pub fn analyse_pose(
    model: &FlexibleModel,
    world_from_tcp: &nalgebra::Isometry3<f64>,
    q_ref: &[f64; 6],
    wrench: Option<&Wrench>,
) -> Result<FlexibleAnalysis, RobotError> {
    let mut data = FlexibleData::new(model);
    let ik = super::robot::RigidIk::new(model);
    let q = ik.solve(model, &mut data, world_from_tcp, &Vector6::from(*q_ref))?;
    analyse(model, &[q[0], q[1], q[2], q[3], q[4], q[5]], wrench)
}

/// TCP pose (world_from_tcp) of the undeformed chain of `model` at actuated angles `q` (rad): the commanded
/// pose, without deformation.
pub fn rigid_tcp_pose(model: &FlexibleModel, q: &[f64; 6]) -> nalgebra::Isometry3<f64> {
    let mut data = FlexibleData::new(model);
    let (z, zero) = (FreeVector::zeros(), Vector6::zeros());
    set_state(
        model,
        &mut data,
        &Vector6::from(*q),
        &zero,
        &zero,
        &z,
        &z,
        &z,
    );
    forward_kinematics(model, &mut data);
    tcp_pose(model, &data)
}

/// Analyse the model at actuated angles `q` (rad); `wrench` (optional) gives the static deflection.
pub fn analyse(
    model: &FlexibleModel,
    q: &[f64; 6],
    wrench: Option<&Wrench>,
) -> Result<FlexibleAnalysis, RobotError> {
    let qv = Vector6::from(*q);
    let mut data = FlexibleData::new(model);
    let lin = linearise(model, &mut data, &qv)?;
    let z = FreeVector::zeros();
    set_state(
        model,
        &mut data,
        &qv,
        &Vector6::zeros(),
        &Vector6::zeros(),
        &lin.x_eq,
        &z,
        &z,
    );
    forward_kinematics(model, &mut data);
    let pose = tcp_pose(model, &data);
    let rigid = rigid_tcp_pose(model, q);
    let c = lin.compliance()?;
    let k = c.try_inverse().ok_or_else(|| singular("TCP compliance"))?;
    let (w, phi) = lin.modes()?;
    let mut modes = Vec::with_capacity(N_FREE);
    for m in 0..N_FREE {
        let p = phi.column(m).into_owned();
        let kp = lin.stiffness * p;
        let total = p.dot(&kp);
        let (mut best, mut share) = (0, f64::MIN);
        for i in 0..N_FREE {
            let s = p[i] * kp[i] / total;
            if s > share {
                share = s;
                best = i;
            }
        }
        let zeta = if w[m] > 0.0 {
            p.dot(&(model.damping * p)) / (2.0 * w[m] * p.dot(&(lin.mass * p)))
        } else {
            0.0
        };
        modes.push(Mode {
            frequency_hz: w[m] / std::f64::consts::TAU,
            damping_ratio: zeta,
            dominant_dof: model.free_names[best].clone(),
            dominant_energy_share: share,
        });
    }
    let deflection = match wrench {
        Some(wr) => {
            let d = lin.deflection(wr)?;
            let act = ActuatedMotion::at_rest(qv);
            let xw = static_equilibrium(model, &mut data, &act, wr, &lin.x_eq, 1e-14, 50)?;
            set_state(
                model,
                &mut data,
                &qv,
                &Vector6::zeros(),
                &Vector6::zeros(),
                &xw,
                &z,
                &z,
            );
            forward_kinematics(model, &mut data);
            let pw = tcp_pose(model, &data);
            Some(Deflection {
                force_n: arr3(&wr.force),
                moment_nm: arr3(&wr.moment),
                translation_m: [d[0], d[1], d[2]],
                rotation_rad: [d[3], d[4], d[5]],
                nonlinear_translation_m: arr3(&(pw.translation.vector - pose.translation.vector)),
            })
        }
        None => None,
    };
    let r = pose.rotation.to_rotation_matrix().into_inner();
    Ok(FlexibleAnalysis {
        joint_deg: q.map(f64::to_degrees),
        tcp_position_m: arr3(&pose.translation.vector),
        tcp_rotation: [
            [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
            [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
            [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
        ],
        rigid_tcp_position_m: arr3(&rigid.translation.vector),
        gravity_sag_m: arr3(&(pose.translation.vector - rigid.translation.vector)),
        gravity_preload_included: true,
        stiffness: arr66(&k),
        compliance: arr66(&c),
        translational_stiffness_n_per_um: [1e-6 / c[(0, 0)], 1e-6 / c[(1, 1)], 1e-6 / c[(2, 2)]],
        modes,
        deflection,
        free_dof_names: model.free_names.clone(),
        mass_matrix: (0..N_FREE)
            .map(|r| (0..N_FREE).map(|cc| lin.mass[(r, cc)]).collect())
            .collect(),
    })
}
