//! Pins the multibody algorithms of the flexible TX200 against independent oracles: CRBA mass matrix symmetric
//! positive definite; M·q̈ + h = RNEA; RNEA = Lagrange's equations from finite differences of the energies;
//! kinetic energy ½q̇ᵀMq̇ = Σ½vᵀIv; TCP Jacobian = finite differences of the forward kinematics; Jᵀ·W = RNEA's
//! external-wrench term; FK of the undeformed chain at the data-sheet check configurations.

use nalgebra::{Isometry3, Vector3, Vector6};
use robot_proc::flexible::dynamics::{
    compute_tcp_jacobian, crba, forward_kinematics, forward_pass, gravity_energy, kinetic_energy,
    rnea, tcp_pose,
};
use robot_proc::flexible::model::{ChainMatrix, ChainVector, FreeMatrix, N_CHAIN};
use robot_proc::flexible::{FlexibleData, FlexibleModel};
use robot_proc::Wrench;

/// Deterministic pseudo-random numbers in [-1, 1] (LCG).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    /// Chain vector: actuated entries scaled by `act`, free ones by `free`.
    fn chain(&mut self, model: &FlexibleModel, act: f64, free: f64) -> ChainVector {
        let mut v = ChainVector::zeros();
        for j in 0..N_CHAIN {
            let s = if model.act_index.contains(&j) {
                act
            } else {
                free
            };
            v[j] = s * self.next();
        }
        v
    }
}

fn model() -> FlexibleModel {
    FlexibleModel::tx200_default().expect("bundled model")
}

fn mass_at(model: &FlexibleModel, data: &mut FlexibleData, q: &ChainVector) -> ChainMatrix {
    data.q = *q;
    forward_kinematics(model, data);
    crba(model, data);
    data.mass
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let m = model();
    let mut d = FlexibleData::new(&m);
    let mut rng = Lcg(1);
    for _ in 0..5 {
        let q = rng.chain(&m, 2.0, 0.05);
        let mm = mass_at(&m, &mut d, &q);
        let asym = (mm - mm.transpose()).abs().max();
        assert!(asym < 1e-10 * mm.abs().max(), "asymmetry {asym}");
        // The free block M_xx is SPD (every free DOF moves some inertia, no two free DOF coincide). The full
        // chain M is only semi-definite: actuated joint i and its axial virtual rotation share axis and point.
        let mx = FreeMatrix::from_fn(|r, c| mm[(m.free_index[r], m.free_index[c])]);
        let ev = mx.symmetric_eigenvalues();
        assert!(ev.min() > 1e-3, "min eigenvalue of M_xx {}", ev.min());
        assert!(mm.symmetric_eigenvalues().min() > -1e-9 * mm.abs().max());
    }
}

#[test]
fn crba_times_acceleration_plus_bias_equals_rnea() {
    let m = model();
    let mut d = FlexibleData::new(&m);
    let mut rng = Lcg(2);
    let w = Wrench {
        force: Vector3::new(120.0, -80.0, 40.0),
        moment: Vector3::new(3.0, -2.0, 1.0),
    };
    for _ in 0..5 {
        let q = rng.chain(&m, 2.0, 0.05);
        let qd = rng.chain(&m, 1.5, 0.5);
        let qdd = rng.chain(&m, 5.0, 20.0);
        d.q = q;
        d.qd = qd;
        d.qdd = ChainVector::zeros();
        rnea(&m, &mut d, &w, true);
        let h = d.tau;
        d.qdd = qdd;
        rnea(&m, &mut d, &w, true);
        let full = d.tau;
        crba(&m, &mut d);
        let lhs = d.mass * qdd + h;
        let err = (lhs - full).amax();
        assert!(err < 1e-9 * full.amax().max(1.0), "M a + h − RNEA = {err}");
    }
}

#[test]
fn kinetic_energy_matches_mass_matrix_quadratic_form() {
    let m = model();
    let mut d = FlexibleData::new(&m);
    let mut rng = Lcg(3);
    for _ in 0..5 {
        d.q = rng.chain(&m, 2.0, 0.05);
        d.qd = rng.chain(&m, 1.5, 0.5);
        d.qdd = ChainVector::zeros();
        forward_pass(&m, &mut d, false);
        let t_bodies = kinetic_energy(&m, &d);
        crba(&m, &mut d);
        let t_m = 0.5 * d.qd.dot(&(d.mass * d.qd));
        assert!((t_bodies - t_m).abs() < 1e-10 * t_m, "{t_bodies} vs {t_m}");
    }
}

/// Lagrange: τ_k = Σ_j M_kj q̈_j + Σ_j (dM/dt)_kj q̇_j − ½ q̇ᵀ (∂M/∂q_k) q̇ + ∂V_g/∂q_k, with ∂M/∂q and
/// ∂V_g/∂q from central finite differences of CRBA and of the gravity potential (no RNEA involved).
#[test]
fn rnea_equals_lagrange_equations_from_finite_differences() {
    let m = model();
    let mut d = FlexibleData::new(&m);
    let mut rng = Lcg(4);
    let q = rng.chain(&m, 1.5, 0.03);
    let qd = rng.chain(&m, 1.0, 0.3);
    let qdd = rng.chain(&m, 3.0, 10.0);
    let h = 1e-6;
    let mut dm_dt = ChainMatrix::zeros();
    let mut quad = ChainVector::zeros();
    let mut dv = ChainVector::zeros();
    for k in 0..N_CHAIN {
        let mut qp = q;
        qp[k] += h;
        let mp = mass_at(&m, &mut d, &qp);
        let vp = gravity_energy(&m, &d);
        let mut qm = q;
        qm[k] -= h;
        let mm = mass_at(&m, &mut d, &qm);
        let vm = gravity_energy(&m, &d);
        let dmk = (mp - mm) / (2.0 * h);
        dm_dt += dmk * qd[k];
        quad[k] = 0.5 * qd.dot(&(dmk * qd));
        dv[k] = (vp - vm) / (2.0 * h);
    }
    let mq = mass_at(&m, &mut d, &q);
    let tau_lagrange = mq * qdd + dm_dt * qd - quad + dv;
    d.q = q;
    d.qd = qd;
    d.qdd = qdd;
    rnea(&m, &mut d, &Wrench::default(), true);
    let err = (d.tau - tau_lagrange).amax();
    let scale = d.tau.amax();
    assert!(
        err < 1e-6 * scale,
        "RNEA − Lagrange = {err} (scale {scale})"
    );
}

#[test]
fn tcp_jacobian_matches_finite_differences_of_fk() {
    let m = model();
    let mut d = FlexibleData::new(&m);
    let mut rng = Lcg(5);
    let q = rng.chain(&m, 1.5, 0.05);
    d.q = q;
    forward_kinematics(&m, &mut d);
    compute_tcp_jacobian(&m, &mut d);
    let jac = d.jacobian;
    let h = 1e-7;
    for k in 0..N_CHAIN {
        let mut qp = q;
        qp[k] += h;
        d.q = qp;
        forward_kinematics(&m, &mut d);
        let pp = tcp_pose(&m, &d);
        let mut qm = q;
        qm[k] -= h;
        d.q = qm;
        forward_kinematics(&m, &mut d);
        let pm = tcp_pose(&m, &d);
        let lin = (pp.translation.vector - pm.translation.vector) / (2.0 * h);
        let ang = (pp.rotation * pm.rotation.inverse()).scaled_axis() / (2.0 * h);
        let col = jac.column(k);
        let err_l = (lin - col.fixed_rows::<3>(0)).amax();
        let err_a = (ang - col.fixed_rows::<3>(3)).amax();
        assert!(err_l < 1e-7 && err_a < 1e-7, "column {k}: {err_l} {err_a}");
    }
}

#[test]
fn jacobian_transpose_wrench_equals_rnea_external_force() {
    let m = model();
    let mut d = FlexibleData::new(&m);
    let mut rng = Lcg(6);
    d.q = rng.chain(&m, 1.5, 0.05);
    d.qd = rng.chain(&m, 1.0, 0.3);
    d.qdd = rng.chain(&m, 3.0, 10.0);
    let w = Wrench {
        force: Vector3::new(150.0, -60.0, 90.0),
        moment: Vector3::new(4.0, 7.0, -3.0),
    };
    rnea(&m, &mut d, &Wrench::default(), true);
    let t0 = d.tau;
    rnea(&m, &mut d, &w, true);
    let t1 = d.tau;
    compute_tcp_jacobian(&m, &mut d);
    let mut wv = Vector6::zeros();
    wv.fixed_rows_mut::<3>(0).copy_from(&w.force);
    wv.fixed_rows_mut::<3>(3).copy_from(&w.moment);
    let jtw = d.jacobian.transpose() * wv;
    let err = ((t0 - t1) - jtw).amax();
    assert!(err < 1e-9 * jtw.amax(), "Jᵀ W mismatch {err}");
}

/// Data-sheet check values (reference data): flange at (250, 0, 2586) mm for q = 0, (2194, 0, 642) mm for
/// q2 = 90°, (1487.4, 0, 554.1) mm with flange z straight down for (0, 45°, 90°, 0, 45°, 0).
#[test]
fn undeformed_fk_matches_data_sheet_check_values() {
    let m = model();
    let mut d = FlexibleData::new(&m);
    let tcp_from_flange = m.flange_from_tcp.inverse();
    let cases: [([f64; 6], [f64; 3]); 3] = [
        ([0.0; 6], [0.250, 0.0, 2.586]),
        ([0.0, 90.0, 0.0, 0.0, 0.0, 0.0], [2.194, 0.0, 0.642]),
        ([0.0, 45.0, 90.0, 0.0, 45.0, 0.0], [1.4874, 0.0, 0.5541]),
    ];
    for (qdeg, p) in cases {
        d.q = ChainVector::zeros();
        for (k, v) in qdeg.iter().enumerate() {
            d.q[m.act_index[k]] = v.to_radians();
        }
        forward_kinematics(&m, &mut d);
        let flange: Isometry3<f64> = tcp_pose(&m, &d) * tcp_from_flange;
        let e = flange.translation.vector - Vector3::from(p);
        assert!(
            e.amax() < 1e-4,
            "{qdeg:?}: flange {:?}",
            flange.translation.vector
        );
    }
    let z = (tcp_pose(&m, &d) * tcp_from_flange).rotation * Vector3::z();
    assert!(
        (z - Vector3::new(0.0, 0.0, -1.0)).amax() < 1e-12,
        "flange z {z:?}"
    );
}

#[test]
fn rotation_error_is_accurate_for_small_angles() {
    use robot_proc::flexible::dynamics::rotation_error;
    for angle in [1e-12, 3e-9, 1e-6, 0.3, 1.2] {
        let axis = nalgebra::Unit::new_normalize(Vector3::new(0.3, -0.5, 0.8));
        let b = nalgebra::Rotation3::from_euler_angles(0.4, -0.2, 1.1);
        let a = nalgebra::Rotation3::from_axis_angle(&axis, angle) * b;
        let e = rotation_error(a.matrix(), b.matrix());
        let err = (e - axis.into_inner() * angle).amax();
        assert!(err < 1e-15 + 1e-12 * angle, "angle {angle}: error {err}");
    }
}

#[test]
fn rigid_ik_round_trip_on_random_reachable_poses() {
    use robot_proc::flexible::robot::RigidIk;
    let m = model();
    let mut d = FlexibleData::new(&m);
    let ik = RigidIk::new(&m);
    let mut rng = Lcg(7);
    let centre = [0.0, 45.0, 90.0, 0.0, 45.0, 0.0].map(f64::to_radians);
    for _ in 0..50 {
        let q = Vector6::from_fn(|k, _| centre[k] + 0.4 * rng.next());
        d.q = ChainVector::zeros();
        for k in 0..6 {
            d.q[m.act_index[k]] = q[k];
        }
        forward_kinematics(&m, &mut d);
        let pose = tcp_pose(&m, &d);
        let q_ref = q + Vector6::from_fn(|_, _| 0.05 * rng.next());
        let sol = ik.solve(&m, &mut d, &pose, &q_ref).unwrap();
        forward_kinematics(&m, &mut d);
        let back = tcp_pose(&m, &d);
        let e = (back.translation.vector - pose.translation.vector).amax();
        assert!(e < 1e-9, "position error {e}");
        assert!(
            (sol - q).amax() < 1e-8,
            "joint error {:e}",
            (sol - q).amax()
        );
    }
}
