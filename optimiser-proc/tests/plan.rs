//! The plan of a job: setpoints at n·dt from rest at the path start to rest at its end, reaching the feed
//! v_f = f_z·z·N, tool axis as the job says, nominal = commanded before any compensation.

use job::Job;
use optimiser_proc::plan::plan_from;

#[test]
fn plan_of_the_paper_case() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("jobs/paper-case.toml");
    let (job, _) = Job::load(&path).unwrap();
    let plan = plan_from(&job.try_trajectory().unwrap(), job.dt()).unwrap();
    let v = 0.1e-3 * 2.0 * 11250.0 / 60.0;
    let sp = &plan.setpoints;
    for (n, s) in sp.iter().enumerate().take(100) {
        assert_eq!(s.header.step, n as u64);
        assert!((s.header.time - n as f64 * 1e-4).abs() < 1e-12);
    }
    assert!((sp[0].position[0] - 1.44244).abs() < 1e-12 && sp[0].feed == 0.0);
    let last = sp.last().unwrap();
    assert!((last.position[0] - 1.53244).abs() < 1e-9 && last.feed.abs() < 1e-9);
    let vmax = sp.iter().map(|s| s.feed).fold(0.0, f64::max);
    assert!((vmax - v).abs() < 1e-9, "feed reached: {vmax}");
    // TCP +z = world −z.
    let o = sp[1000].orientation;
    let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        o[3], o[0], o[1], o[2],
    ));
    assert!((q * nalgebra::Vector3::z() - nalgebra::Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
    // Before compensation the command is the nominal path.
    for (s, nom) in sp.iter().zip(&plan.nominal) {
        assert!((nalgebra::Vector3::from(s.position) - nom).norm() < 1e-12);
    }
}
