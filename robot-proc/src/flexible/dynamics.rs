//! Recursive multibody dynamics over the extended chain (paper Eq. 1, M(q)q̈ + h(q,q̇) = τ):
//! recursive Newton–Euler inverse dynamics (RNEA, Featherstone 2008 §5.3), composite-rigid-body mass matrix
//! (CRBA, §6.2), forward kinematics, the geometric TCP Jacobian and the energies — all in body coordinates.
//!
//! Gravity enters RNEA as a fictitious base acceleration −g; the TCP wrench (world, about the TCP) enters as an
//! external force on the flange body, so the free part of `tau` is `M q̈ + h − g(q) − Jᵀ W`.

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3, Vector6};

use super::data::FlexibleData;
use super::model::{ChainVector, FlexibleModel, FreeVector, JointKind, N_ACT};
use super::spatial::Placement;
use crate::sim::Wrench;

/// Scatter actuated and free values into a chain-ordered vector.
#[inline]
pub fn scatter(
    model: &FlexibleModel,
    act: &Vector6<f64>,
    free: &FreeVector,
    out: &mut ChainVector,
) {
    for k in 0..N_ACT {
        out[model.act_index[k]] = act[k];
    }
    for (k, &c) in model.free_index.iter().enumerate() {
        out[c] = free[k];
    }
}

/// Gather the free part of a chain-ordered vector.
#[inline]
pub fn gather_free(model: &FlexibleModel, v: &ChainVector) -> FreeVector {
    FreeVector::from_fn(|k, _| v[model.free_index[k]])
}

/// Set positions, velocities and accelerations (actuated prescribed, free) into `data.q/qd/qdd`.
#[allow(clippy::too_many_arguments)]
pub fn set_state(
    model: &FlexibleModel,
    data: &mut FlexibleData,
    qa: &Vector6<f64>,
    qda: &Vector6<f64>,
    qdda: &Vector6<f64>,
    x: &FreeVector,
    xd: &FreeVector,
    xdd: &FreeVector,
) {
    scatter(model, qa, x, &mut data.q);
    scatter(model, qda, xd, &mut data.qd);
    scatter(model, qdda, xdd, &mut data.qdd);
}

/// Child pose in the parent body frame for chain joint `j` at coordinate `q`.
#[inline]
fn joint_transform(model: &FlexibleModel, j: usize, q: f64) -> Placement {
    let cj = &model.chain[j];
    match cj.kind {
        JointKind::Revolute => {
            let rot = match cj.coordinate_axis {
                Some(k) => {
                    let r = super::spatial::coordinate_rotation(k, q);
                    if cj.unrotated {
                        r
                    } else {
                        cj.placement.rot * r
                    }
                }
                None => cj.placement.rot * super::spatial::axis_angle(&cj.axis, q),
            };
            Placement {
                rot,
                pos: cj.placement.pos,
            }
        }
        JointKind::Prismatic => Placement {
            rot: cj.placement.rot,
            pos: cj.placement.pos + cj.placement.rot * (cj.axis * q),
        },
    }
}

#[inline]
fn base_placement(model: &FlexibleModel) -> Placement {
    Placement {
        rot: model
            .world_from_base
            .rotation
            .to_rotation_matrix()
            .into_inner(),
        pos: model.world_from_base.translation.vector,
    }
}

/// Forward kinematics at `data.q`: fills `joint_pose` and `world_pose`.
pub fn forward_kinematics(model: &FlexibleModel, data: &mut FlexibleData) {
    let mut world = base_placement(model);
    for j in 0..model.chain.len() {
        let x = joint_transform(model, j, data.q[j]);
        world = match model.chain[j].elementary {
            Some(k) => x.composed_after_coordinate(&world, k),
            None => world.compose(&x),
        };
        data.joint_pose[j] = x;
        data.world_pose[j] = world;
    }
}

/// Forward pass: kinematics, body velocities and spatial accelerations at `data.q/qd/qdd`; with `gravity`
/// the base accelerates at −g (so the accelerations include gravity, as RNEA needs).
pub fn forward_pass(model: &FlexibleModel, data: &mut FlexibleData, gravity: bool) {
    forward_pass_with(model, data, gravity, true);
}

/// [`forward_pass`] for new rates and accelerations at the positions of the last [`forward_kinematics`] or
/// [`forward_pass`] (`data.q` unchanged since): the placements are reused, not recomputed (the same values).
pub fn forward_pass_at_same_positions(
    model: &FlexibleModel,
    data: &mut FlexibleData,
    gravity: bool,
) {
    forward_pass_with(model, data, gravity, false);
}

fn forward_pass_with(
    model: &FlexibleModel,
    data: &mut FlexibleData,
    gravity: bool,
    positions: bool,
) {
    let base = base_placement(model);
    let mut world = base;
    let mut w = Vector3::zeros();
    let mut v = Vector3::zeros();
    let mut aw = Vector3::zeros();
    let mut av = if gravity {
        -(base.rot.transpose() * model.gravity)
    } else {
        Vector3::zeros()
    };
    for j in 0..model.chain.len() {
        let cj = &model.chain[j];
        let x = if positions {
            let x = joint_transform(model, j, data.q[j]);
            world = match cj.elementary {
                Some(k) => x.composed_after_coordinate(&world, k),
                None => world.compose(&x),
            };
            data.joint_pose[j] = x;
            data.world_pose[j] = world;
            x
        } else {
            data.joint_pose[j]
        };
        let ((wc, vc), (awc, avc)) = match cj.elementary {
            Some(k) => (
                x.motion_to_child_coordinate(k, &w, &v),
                x.motion_to_child_coordinate(k, &aw, &av),
            ),
            None => (x.motion_to_child(&w, &v), x.motion_to_child(&aw, &av)),
        };
        let (qd, qdd) = (data.qd[j], data.qdd[j]);
        match cj.kind {
            JointKind::Revolute => {
                let s = cj.axis;
                w = wc + s * qd;
                v = vc;
                // a = X a_p + S q̈ + v × (S q̇), with (ω,v) × (s,0) = (ω × s, v × s)
                aw = awc + s * qdd + w.cross(&s) * qd;
                av = avc + v.cross(&s) * qd;
            }
            JointKind::Prismatic => {
                let s = cj.axis;
                w = wc;
                v = vc + s * qd;
                // (ω,v) × (0,s) = (0, ω × s)
                aw = awc;
                av = avc + s * qdd + w.cross(&s) * qd;
            }
        }
        data.vel_w[j] = w;
        data.vel_v[j] = v;
        data.acc_w[j] = aw;
        data.acc_v[j] = av;
    }
}

/// Recursive Newton–Euler inverse dynamics at `data.q/qd/qdd`: `data.tau = M q̈ + h(q,q̇) − g(q) − Jᵀ W`
/// (gravity term only when `gravity`). `wrench` acts ON the tool at the TCP (world frame).
pub fn rnea(model: &FlexibleModel, data: &mut FlexibleData, wrench: &Wrench, gravity: bool) {
    forward_pass(model, data, gravity);
    let n = model.chain.len();
    // Body forces f = I a + v ×* (I v) − f_ext.
    for j in 0..n {
        let ib = &model.chain[j].inertia;
        if ib.mass == 0.0 {
            data.force_n[j] = Vector3::zeros();
            data.force_f[j] = Vector3::zeros();
            continue;
        }
        let (w, v) = (data.vel_w[j], data.vel_v[j]);
        let (hn, hf) = ib.mul(&w, &v);
        let (an, af) = ib.mul(&data.acc_w[j], &data.acc_v[j]);
        // (ω,v) ×* (n,f) = (ω × n + v × f, ω × f)
        data.force_n[j] = an + w.cross(&hn) + v.cross(&hf);
        data.force_f[j] = af + w.cross(&hf);
    }
    // External wrench on the last body (the flange), moment about its origin, body coordinates.
    let last = n - 1;
    let wp = data.world_pose[last];
    let p_tcp = wp.pos + wp.rot * model.last_from_tcp.pos;
    let m_o = wrench.moment + (p_tcp - wp.pos).cross(&wrench.force);
    data.force_n[last] -= wp.rot.transpose() * m_o;
    data.force_f[last] -= wp.rot.transpose() * wrench.force;
    // Backward pass.
    for j in (0..n).rev() {
        let cj = &model.chain[j];
        data.tau[j] = match cj.kind {
            JointKind::Revolute => cj.axis.dot(&data.force_n[j]),
            JointKind::Prismatic => cj.axis.dot(&data.force_f[j]),
        };
        if j > 0 {
            let x = &data.joint_pose[j];
            let (pn, pf) = match cj.elementary {
                Some(k) => x.force_to_parent_coordinate(k, &data.force_n[j], &data.force_f[j]),
                None => x.force_to_parent(&data.force_n[j], &data.force_f[j]),
            };
            data.force_n[j - 1] += pn;
            data.force_f[j - 1] += pf;
        }
    }
}

/// Composite-rigid-body algorithm: `data.mass` = joint-space mass matrix at `data.joint_pose`
/// (call [`forward_kinematics`] or [`forward_pass`] first).
pub fn crba(model: &FlexibleModel, data: &mut FlexibleData) {
    let n = model.chain.len();
    for j in 0..n {
        data.composite[j] = model.chain[j].inertia.matrix();
        data.xform[j] = data.joint_pose[j].motion_matrix_to_child();
    }
    for j in (1..n).rev() {
        let ic = data.xform[j].transpose() * data.composite[j] * data.xform[j];
        data.composite[j - 1] += ic;
    }
    for i in 0..n {
        let cj = &model.chain[i];
        let mut s = Vector6::zeros();
        match cj.kind {
            JointKind::Revolute => s.fixed_rows_mut::<3>(0).copy_from(&cj.axis),
            JointKind::Prismatic => s.fixed_rows_mut::<3>(3).copy_from(&cj.axis),
        }
        let mut f = data.composite[i] * s;
        data.mass[(i, i)] = s.dot(&f);
        let mut j = i;
        while j > 0 {
            f = data.xform[j].transpose() * f;
            j -= 1;
            let sj = &model.chain[j];
            let m = match sj.kind {
                JointKind::Revolute => sj.axis.dot(&f.fixed_rows::<3>(0)),
                JointKind::Prismatic => sj.axis.dot(&f.fixed_rows::<3>(3)),
            };
            data.mass[(i, j)] = m;
            data.mass[(j, i)] = m;
        }
    }
}

/// Actual TCP pose `world_from_tcp` from `data.world_pose`.
pub fn tcp_pose(model: &FlexibleModel, data: &FlexibleData) -> Isometry3<f64> {
    let wp = tcp_placement(model, data);
    let rot =
        UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(wp.rot));
    Isometry3::from_parts(Translation3::from(wp.pos), rot)
}

/// Actual `world_from_tcp` as a placement (rotation matrix + origin) from `data.world_pose`.
#[inline]
pub fn tcp_placement(model: &FlexibleModel, data: &FlexibleData) -> Placement {
    data.world_pose[model.chain.len() - 1].compose(&model.last_from_tcp)
}

/// TCP linear and angular velocity (world) from the last [`forward_pass`].
pub fn tcp_velocity(model: &FlexibleModel, data: &FlexibleData) -> (Vector3<f64>, Vector3<f64>) {
    let last = model.chain.len() - 1;
    let r = model.last_from_tcp.pos;
    let (w, v) = (data.vel_w[last], data.vel_v[last]);
    let rot = data.world_pose[last].rot;
    (rot * (v + w.cross(&r)), rot * w)
}

/// TCP classical linear and angular acceleration (world) from the last [`forward_pass`] without gravity.
pub fn tcp_acceleration(
    model: &FlexibleModel,
    data: &FlexibleData,
) -> (Vector3<f64>, Vector3<f64>) {
    let last = model.chain.len() - 1;
    let r = model.last_from_tcp.pos;
    let (w, v) = (data.vel_w[last], data.vel_v[last]);
    let (aw, av) = (data.acc_w[last], data.acc_v[last]);
    let vt = v + w.cross(&r);
    let at = av + aw.cross(&r) + w.cross(&vt);
    let rot = data.world_pose[last].rot;
    (rot * at, rot * aw)
}

/// Geometric TCP Jacobian (rows v_tcp; ω, world frame) at `data.world_pose` into `data.jacobian`.
pub fn compute_tcp_jacobian(model: &FlexibleModel, data: &mut FlexibleData) {
    let n = model.chain.len();
    let wl = data.world_pose[n - 1];
    let p_tcp = wl.pos + wl.rot * model.last_from_tcp.pos;
    for j in 0..n {
        let cj = &model.chain[j];
        let wp = data.world_pose[j];
        let a = wp.rot * cj.axis;
        let (lin, ang) = match cj.kind {
            JointKind::Revolute => (a.cross(&(p_tcp - wp.pos)), a),
            JointKind::Prismatic => (a, Vector3::zeros()),
        };
        data.jacobian.fixed_view_mut::<3, 1>(0, j).copy_from(&lin);
        data.jacobian.fixed_view_mut::<3, 1>(3, j).copy_from(&ang);
    }
}

/// Kinetic energy Σ ½ vᵀ I v of the bodies from the last [`forward_pass`] (J).
pub fn kinetic_energy(model: &FlexibleModel, data: &FlexibleData) -> f64 {
    let mut t = 0.0;
    for (j, cj) in model.chain.iter().enumerate() {
        if cj.inertia.mass > 0.0 {
            let (w, v) = (data.vel_w[j], data.vel_v[j]);
            let (hn, hf) = cj.inertia.mul(&w, &v);
            t += 0.5 * (w.dot(&hn) + v.dot(&hf));
        }
    }
    t
}

/// Gravitational potential energy −Σ m gᵀ p_com (J) at `data.world_pose`.
pub fn gravity_energy(model: &FlexibleModel, data: &FlexibleData) -> f64 {
    let mut e = 0.0;
    for (j, cj) in model.chain.iter().enumerate() {
        if cj.inertia.mass > 0.0 {
            let wp = data.world_pose[j];
            let c = wp.pos + wp.rot * cj.inertia.com();
            e -= cj.inertia.mass * model.gravity.dot(&c);
        }
    }
    e
}

/// Rotation-error vector log(R_a R_bᵀ) (rad, world): the rotation taking b to a.
/// Uses θ = atan2(|v|, (tr R − 1)/2) with v = vee((R − Rᵀ)/2) = sin θ · axis, which stays accurate for small
/// angles (an acos of the trace loses everything below ≈ 1e-8 rad).
pub fn rotation_error(a: &Matrix3<f64>, b: &Matrix3<f64>) -> Vector3<f64> {
    let r = a * b.transpose();
    let v = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5;
    let c = 0.5 * (r.trace() - 1.0);
    let s = v.norm();
    if c < 0.0 {
        // Beyond 90°: the axis from the skew part degrades near 180°; use the general conversion.
        return nalgebra::Rotation3::from_matrix_unchecked(r).scaled_axis();
    }
    if s < 1e-300 {
        return Vector3::zeros();
    }
    v * (s.atan2(c) / s)
}
