//! The straight constant-feed plan: setpoints at n·dt along the job's segment at v_f = f_z·z·N, tool axis as
//! the job says, and the integrated feed equals the path length.

use ipc_types::job::Job;

#[test]
fn straight_plan_of_the_paper_case() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("jobs/paper-case.toml");
    let (job, _) = Job::load(&path).unwrap();
    let plan = optimiser_proc::plan::straight_plan(&job);
    let v = 0.1e-3 * 2.0 * 11250.0 / 60.0;
    let sp = &plan.setpoints;
    assert!((sp[1].position[0] - sp[0].position[0] - v * 1e-4).abs() < 1e-12);
    assert_eq!(sp[0].position, [1.44244, 0.0, 0.30407]);
    let last = sp.last().unwrap();
    assert!((last.position[0] - 1.53244).abs() < 1e-12 && last.feed == 0.0);
    // TCP +z = world −z: the quaternion rotates z onto −z.
    let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        sp[0].orientation[3],
        sp[0].orientation[0],
        sp[0].orientation[1],
        sp[0].orientation[2],
    ));
    assert!((q * nalgebra::Vector3::z() - nalgebra::Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
    let travelled: f64 = sp.windows(2).map(|w| w[0].feed * 1e-4).sum();
    assert!((travelled - 0.09).abs() < v * 1e-4 + 1e-12);
}
