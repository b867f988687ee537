//! The controller's static gravity calibration: at rest under gravity the calibrated flexible robot puts the
//! TCP on the first setpoint (the uncalibrated one sags by more than a millimetre).

use nalgebra::Vector3;
use robot_proc::gravity::GravityCalibrated;
use robot_proc::sample_models::case_start_pose;
use robot_proc::{FlexibleRobot, RobotSimulator, TcpCommand};

fn at_rest() -> TcpCommand {
    TcpCommand {
        pose: case_start_pose(),
        linear_velocity: Vector3::zeros(),
        angular_velocity: Vector3::zeros(),
        linear_acceleration: Vector3::zeros(),
        angular_acceleration: Vector3::zeros(),
    }
}

#[test]
fn calibrated_start_puts_the_tcp_on_the_setpoint() {
    let cmd = at_rest();
    let mut raw = FlexibleRobot::tx200_default().unwrap();
    let sag = (raw.start(&cmd, 1e-4).unwrap().pose.translation.vector
        - cmd.pose.translation.vector)
        .norm();
    assert!(sag > 1e-3, "uncalibrated sag {sag} m");
    let mut cal = GravityCalibrated::new(Box::new(FlexibleRobot::tx200_default().unwrap()));
    let s = cal.start(&cmd, 1e-4).unwrap();
    let e = (s.pose.translation.vector - cmd.pose.translation.vector).norm();
    assert!(e < 1e-9, "calibrated TCP off the setpoint by {e} m");
    let r = (s.pose.rotation.inverse() * cmd.pose.rotation).angle();
    assert!(r < 1e-9, "orientation off by {r} rad");
    assert!(
        (cal.offset().norm() - sag).abs() < 0.1 * sag,
        "the correction is about the sag"
    );
}
