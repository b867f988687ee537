//! Pins the robot's own check of the job (`robot_proc::checks::check_reach`): the paper-case job passes with one
//! checked sample every `REACH_STRIDE` samples of its nominal trajectory plus the last one, and a job whose
//! `path.end_mm` (or whose program) is far out of reach fails with the error located at that key's line of the job file.

use std::path::PathBuf;

use job::{Job, JobSource};
use robot_proc::checks::{check_reach, REACH_STRIDE};

fn paper_case() -> JobSource {
    let file =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../optimiser-proc/jobs/paper-case.toml");
    let text = std::fs::read_to_string(&file).expect("paper-case job");
    JobSource {
        file: file.display().to_string(),
        text,
    }
}

#[test]
fn paper_case_is_reached_and_reports_the_samples_checked() {
    let src = paper_case();
    let job = Job::parse(&src).expect("paper-case job is valid");
    let traj = job.trajectory(&src).expect("nominal trajectory");
    // Samples at t_n = n·dt, n = 0 … ⌈T/dt⌉.
    let n = (traj.profile.duration() / job.dt()).ceil() as usize + 1;
    // The 90 mm pass at 37.5 mm/s takes more than 2.4 s.
    assert!(n > 24_000, "{n} samples");
    let expected = n.div_ceil(REACH_STRIDE) + usize::from(!(n - 1).is_multiple_of(REACH_STRIDE));
    // 25 227 samples today: 505 multiples of the stride and the last one, 506 checked.
    let checked = check_reach(&job, &src).expect("the paper case is reachable");
    assert_eq!(
        checked, expected as u64,
        "{n} samples, stride {REACH_STRIDE}"
    );
}

#[test]
fn end_out_of_reach_is_located_at_path_end_mm() {
    let mut src = paper_case();
    let before = "end_mm = [1532.44, 0.0, 304.07]";
    assert!(src.text.contains(before), "paper case end point changed");
    src.text = src.text.replace(before, "end_mm = [4000.0, 0.0, 304.07]");
    let line = src
        .text
        .lines()
        .position(|l| l.starts_with("end_mm"))
        .expect("end_mm line")
        + 1;
    let job = Job::parse(&src).expect("the edited job is valid as a file");
    let err = check_reach(&job, &src)
        .expect_err("4 m from the base is out of reach")
        .to_string();
    assert!(err.contains("path.end_mm"), "{err}");
    assert!(err.contains(&format!("paper-case.toml:{line}:")), "{err}");
    assert!(
        err.contains("a pose the robot reaches from robot.reference_configuration_deg"),
        "{err}"
    );
}

#[test]
fn program_out_of_reach_is_located_at_path_program() {
    // The paper case as a G-code job, its program frame moved 2.5 m further out in x: the program's pass leaves
    // the TX200's reach (2194 mm to the flange) and the error names `path.program` at its line.
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../optimiser-proc/jobs/paper-case-gcode.toml");
    let text = std::fs::read_to_string(&file).expect("paper-case G-code job");
    let before = "program_origin_mm = [1457.44, 0.0, 306.07]";
    assert!(text.contains(before), "paper case program origin changed");
    let src = JobSource {
        file: file.display().to_string(),
        text: text.replace(before, "program_origin_mm = [3957.44, 0.0, 306.07]"),
    };
    let line = src
        .text
        .lines()
        .position(|l| l.starts_with("program ="))
        .expect("program line")
        + 1;
    let job = Job::parse(&src).expect("the edited job is valid as a file");
    let err = check_reach(&job, &src)
        .expect_err("the moved program is out of reach")
        .to_string();
    assert!(
        err.contains(&format!("paper-case-gcode.toml:{line}: path.program")),
        "{err}"
    );
}
