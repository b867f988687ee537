//! Pins the calibration of the bundled TX200 flexible model at the case pose: TCP stiffness normal to the feed
//! (world y) within 0.3–1 N/µm and the lowest natural frequencies within 10–40 Hz; model-file validation.

use robot_proc::flexible::analyse::{analyse, analyse_pose};
use robot_proc::flexible::FlexibleModel;
use robot_proc::Wrench;

const CASE_Q_DEG: [f64; 6] = [0.0, 45.0, 90.0, 0.0, 45.0, 0.0];

fn case_q() -> [f64; 6] {
    CASE_Q_DEG.map(f64::to_radians)
}

#[test]
fn case_pose_stiffness_and_frequencies_in_target_range() {
    let model = FlexibleModel::tx200_default().unwrap();
    let w = Wrench {
        force: nalgebra::Vector3::new(0.0, 100.0, 0.0),
        moment: nalgebra::Vector3::zeros(),
    };
    let a = analyse(&model, &case_q(), Some(&w)).unwrap();
    println!("tcp {:?} sag {:?}", a.tcp_position_m, a.gravity_sag_m);
    println!("k (N/um) x,y,z = {:?}", a.translational_stiffness_n_per_um);
    for m in a.modes.iter().take(8) {
        println!(
            "{:8.2} Hz  zeta {:.4}  {} ({:.2})",
            m.frequency_hz, m.damping_ratio, m.dominant_dof, m.dominant_energy_share
        );
    }
    println!("deflection {:?}", a.deflection);
    let ky = a.translational_stiffness_n_per_um[1];
    assert!((0.3..=1.0).contains(&ky), "k_y = {ky} N/µm");
    let f1 = a.modes[0].frequency_hz;
    assert!((10.0..=40.0).contains(&f1), "f1 = {f1} Hz");
    // Tool axis straight down, TCP 250 mm below the flange at (1487.4, 0, 554.1) mm (rigid).
    let r = a.rigid_tcp_position_m;
    assert!(
        (r[0] - 1.4874).abs() < 2e-4 && r[1].abs() < 1e-9 && (r[2] - 0.3041).abs() < 2e-4,
        "{r:?}"
    );
}

#[test]
fn analyse_at_pose_equals_analyse_at_joints() {
    let model = FlexibleModel::tx200_default().unwrap();
    let a = analyse(&model, &case_q(), None).unwrap();
    let kin = robot_proc::Kinematics::tx200(nalgebra::Isometry3::identity(), model.flange_from_tcp);
    let pose = kin.fk(&case_q());
    let b = analyse_pose(&model, &pose, &[0.0, 0.7, 1.5, 0.0, 0.8, 0.0], None).unwrap();
    for k in 0..6 {
        assert!(
            (a.joint_deg[k] - b.joint_deg[k]).abs() < 1e-6,
            "{:?} vs {:?}",
            a.joint_deg,
            b.joint_deg
        );
    }
    assert!((a.modes[0].frequency_hz - b.modes[0].frequency_hz).abs() < 1e-6);
    // The rigid TCP of the flexible model's chain equals the shared kinematics' FK.
    let r = nalgebra::Vector3::from(a.rigid_tcp_position_m);
    assert!(
        (r - pose.translation.vector).amax() < 1e-12,
        "{r:?} vs {:?}",
        pose.translation.vector
    );
}
