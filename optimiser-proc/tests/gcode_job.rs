//! A job whose `[path]` is a G-code program: it plans the same trajectory as the equivalent straight job, places
//! the program frame as the job says, and refuses bad programs with the file and line (exit code 2) before any
//! simulation.

use std::path::{Path, PathBuf};

use job::{Job, JobError};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use optimiser_proc::plan::plan_from;
use optimiser_proc::workflow::prepare_trajectory;

fn jobs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("jobs")
}

fn gcode_job_text() -> String {
    std::fs::read_to_string(jobs_dir().join("paper-case-gcode.toml")).unwrap()
}

/// A fresh folder holding `job.toml` with `job_text` and the given programs; returns the job file.
fn scratch(name: &str, job_text: &str, programs: &[(&str, &str)]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("gcode-job-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for (file, text) in programs {
        std::fs::write(dir.join(file), text).unwrap();
    }
    let job = dir.join("job.toml");
    std::fs::write(&job, job_text).unwrap();
    job
}

fn line_of(text: &str, prefix: &str) -> usize {
    text.lines().position(|l| l.starts_with(prefix)).unwrap() + 1
}

#[test]
fn gcode_job_plans_the_same_path_as_the_straight_job() {
    let (straight, _) = Job::load(&jobs_dir().join("paper-case.toml")).unwrap();
    let (gcode, src) = Job::load(&jobs_dir().join("paper-case-gcode.toml")).unwrap();
    let a = straight.try_trajectory().unwrap();
    let b = gcode.try_trajectory().unwrap();
    // Hand value: 1532.44 − 1442.44 = 90 mm.
    let (la, lb) = (a.path.length(), b.path.length());
    assert!((la - 0.090).abs() < 1e-9, "straight length {la}");
    assert!((la - lb).abs() < 1e-6, "lengths {la} vs {lb}");
    let mut worst: f64 = 0.0;
    for k in 0..=900 {
        let s = la * k as f64 / 900.0;
        let d = (a.path.position(s) - b.path.position(s)).norm();
        worst = worst.max(d);
        let ang = a.path.orientation(s).angle_to(&b.path.orientation(s));
        assert!(ang < 1e-9, "orientation differs by {ang} rad at s = {s}");
    }
    assert!(worst < 1e-6, "positions differ by up to {worst} m");
    // The program's F2250 mm/min is the job's f_z·z·N = 37.5 mm/s: same profile, same setpoints.
    assert!((b.profile.feed() - 0.0375).abs() < 1e-12);
    let pa = plan_from(&a, straight.dt()).unwrap();
    let (_, pb) = prepare_trajectory(&gcode, &src).unwrap();
    assert_eq!(pa.setpoints.len(), pb.setpoints.len());
    for (x, y) in pa.setpoints.iter().zip(&pb.setpoints) {
        let d = (Vector3::from(x.position) - Vector3::from(y.position)).norm();
        assert!(
            d < 1e-6 && (x.s - y.s).abs() < 1e-6,
            "step {}: {d} m",
            x.header.step
        );
    }
    // The first/last point of the path agree with the straight job (the sliced band derived from them is
    // cutter-proc's, checked there).
    let (ea, eb) = (straight.path_endpoints(), gcode.path_endpoints());
    for i in 0..3 {
        assert!((ea.0[i] - eb.0[i]).abs() < 1e-12 && (ea.1[i] - eb.1[i]).abs() < 1e-12);
    }
}

#[test]
fn program_frame_is_placed_by_origin_and_rpy() {
    // A 20 mm pass along program +x, program frame yawed by 90°: the pass runs along world +y.
    let job_text = gcode_job_text()
        .replace("\"paper-case.nc\"", "\"yaw.nc\"")
        .replace("[1457.44, 0.0, 306.07]", "[1450.0, -10.0, 304.0]")
        .replace(
            "program_rpy_deg = [0.0, 0.0, 0.0]",
            "program_rpy_deg = [0.0, 0.0, 90.0]",
        );
    let nc = "G21 G90\nG0 X0 Y0 Z0\nG1 X20. F2250.\n";
    let file = scratch("yaw", &job_text, &[("yaw.nc", nc)]);
    let (job, _) = Job::load(&file).unwrap();
    let traj = job.try_trajectory().unwrap();
    let l = traj.path.length();
    assert!((l - 0.020).abs() < 1e-9);
    for (s, hand) in [(0.0, [1.450, -0.010, 0.304]), (l, [1.450, 0.010, 0.304])] {
        let p = traj.path.position(s);
        assert!((p - Vector3::from(hand)).norm() < 1e-12, "s = {s}: {p:?}");
    }
    // Tool +x along the feed (world +y), +z down.
    let q = traj.path.orientation(0.0);
    assert!((q * Vector3::x() - Vector3::y()).norm() < 1e-12);
    assert!((q * Vector3::z() + Vector3::z()).norm() < 1e-12);

    // General roll-pitch-yaw: the job's own transform (ipc-types, by hand) agrees with nalgebra's
    // Rz(yaw)·Ry(pitch)·Rx(roll) used for the path.
    let job_text = gcode_job_text()
        .replace("\"paper-case.nc\"", "\"rpy.nc\"")
        .replace(
            "program_rpy_deg = [0.0, 0.0, 0.0]",
            "program_rpy_deg = [10.0, -20.0, 30.0]",
        );
    let nc = "G21 G90\nG0 X-15. Y3. Z-2.\nG1 X10. F2250.\nG1 Y8. Z-3.\n";
    let file = scratch("rpy", &job_text, &[("rpy.nc", nc)]);
    let (job, _) = Job::load(&file).unwrap();
    let traj = job.try_trajectory().unwrap();
    let iso = Isometry3::from_parts(
        Translation3::new(1.45744, 0.0, 0.30607),
        UnitQuaternion::from_euler_angles(
            10f64.to_radians(),
            (-20f64).to_radians(),
            30f64.to_radians(),
        ),
    );
    let (start, end) = job.path_endpoints();
    let hand_start = iso * Point3::new(-0.015, 0.003, -0.002);
    let hand_end = iso * Point3::new(0.010, 0.008, -0.003);
    assert!((Vector3::from(start) - hand_start.coords).norm() < 1e-12);
    assert!((Vector3::from(end) - hand_end.coords).norm() < 1e-12);
    assert!((traj.path.position(0.0) - hand_start.coords).norm() < 1e-12);
    assert!((traj.path.position(traj.path.length()) - hand_end.coords).norm() < 1e-12);
}

#[test]
fn plunge_program_keeps_the_depth_of_cut_and_its_feeds() {
    // Rapid above the entry, plunge in the air at F600, then the pass at F2250: the path starts 5 mm above
    // the stock top and reaches the pass depth.
    let nc = "G21 G90 G17\nG0 X-15. Y0. Z5.\nG1 Z-2. F600.\nG1 X75. F2250.\nG0 Z5.\nM30\n";
    let file = scratch("plunge", &gcode_job_text(), &[("paper-case.nc", nc)]);
    let (job, src) = Job::load(&file).unwrap();
    let (start, end) = job.path_endpoints();
    assert!((start[2] - 0.31107).abs() < 1e-12 && (end[0] - 1.53244).abs() < 1e-12);
    let (_, plan) = prepare_trajectory(&job, &src).unwrap();
    let traj = job.try_trajectory().unwrap();
    // 7 mm plunge + 90 mm pass; the corner node stays on the path, the corner is rounded within the two
    // adjacent 1 mm sections (bisector tangent), which changes the length by a fraction of a section.
    let l = traj.path.length();
    assert!((l - 0.097).abs() < 2e-4, "length {l}");
    assert!((traj.path.position(l) - Vector3::new(1.53244, 0.0, 0.30407)).norm() < 1e-12);
    // The plunge never runs faster than its F600 = 10 mm/s; the pass reaches 37.5 mm/s.
    let plunge_end = traj.path.block_spans()[0].s_end;
    assert!(
        (plunge_end - 0.007).abs() < 1e-3,
        "plunge ends at s = {plunge_end}"
    );
    let fastest_plunge = plan
        .setpoints
        .iter()
        .filter(|s| s.s < plunge_end - 1e-9)
        .map(|s| s.feed)
        .fold(0.0, f64::max);
    assert!(
        fastest_plunge <= 0.010 + 1e-12,
        "plunge at {fastest_plunge} m/s"
    );
    let fastest = plan.setpoints.iter().map(|s| s.feed).fold(0.0, f64::max);
    assert!((fastest - 0.0375).abs() < 1e-9, "top feed {fastest}");
}

#[test]
fn unsupported_word_names_program_file_and_line() {
    let nc = "G21 G90 G17\nG0 X-15. Y0. Z5.\nG0 Z-2.\nG41 G1 X75. F2250.\nM30\n";
    let file = scratch("bad-word", &gcode_job_text(), &[("paper-case.nc", nc)]);
    let e = Job::load(&file).unwrap_err();
    match &e {
        JobError::Parse {
            file,
            line,
            message,
        } => {
            assert!(file.ends_with("paper-case.nc"), "{file}");
            assert_eq!(*line, 4);
            assert!(message.contains("G41"), "{message}");
        }
        other => panic!("expected a parse error, got {other}"),
    }
    assert!(e.to_string().contains("paper-case.nc:4:"), "{e}");
    // The binary refuses it with exit code 2 and the same location (`setpoints` reads the job as `run` and
    // `check` do, without joining a process set).
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_optimiser-proc"))
        .args(["setpoints", "--job"])
        .arg(&file)
        .arg("--out")
        .arg(file.with_file_name("setpoints.csv"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("paper-case.nc:4:") && stderr.contains("G41"),
        "{stderr}"
    );
}

#[test]
fn rapid_between_feed_moves_is_simulated_at_the_rapid_speed_with_stops() {
    // A 45 mm pass, a 10 mm rapid along the same line, a 35 mm pass: one trajectory of 90 mm.
    let nc = "G21 G90\nG0 X-15. Y0. Z-2.\nG1 X30. F2250.\nG0 X40.\nG1 X75.\n";
    let text = gcode_job_text().replace("tool_axis = ", "rapid_speed_mm_s = 60.0\ntool_axis = ");
    let file = scratch("rapid", &text, &[("paper-case.nc", nc)]);
    let (job, src) = Job::load(&file).unwrap();
    let (traj, plan) = prepare_trajectory(&job, &src).unwrap();
    assert!((traj.path.length() - 0.090).abs() < 1e-12);
    assert_eq!(traj.path.feed_runs().len(), 2);
    let stops = traj.path.stops();
    assert_eq!(stops.len(), 2);
    assert!((stops[0] - 0.045).abs() < 1e-12 && (stops[1] - 0.055).abs() < 1e-12);
    // At rest at both stops; the rapid at (at most) 60 mm/s, the passes at (at most) F2250 = 37.5 mm/s.
    let mut top_rapid: f64 = 0.0;
    for sp in &plan.setpoints {
        if traj.path.is_rapid_at(sp.s) {
            top_rapid = top_rapid.max(sp.feed);
        } else {
            assert!(
                sp.feed <= 0.0375 * (1.0 + 1e-12),
                "{} at s = {}",
                sp.feed,
                sp.s
            );
        }
    }
    assert!(
        top_rapid > 0.030 && top_rapid <= 0.060 * (1.0 + 1e-12),
        "{top_rapid}"
    );
    for &s in stops {
        let t = traj.profile.time_at(s);
        assert!(traj.profile.eval(t).s_dot.abs() < 1e-9);
    }
    // The rapid speed is range-checked at its line.
    let bad = gcode_job_text().replace("tool_axis = ", "rapid_speed_mm_s = 0.0\ntool_axis = ");
    let file = scratch("rapid-bad", &bad, &[("paper-case.nc", nc)]);
    let e = Job::load(&file).unwrap_err().to_string();
    let line = line_of(&bad, "rapid_speed_mm_s");
    assert!(
        e.contains(&format!("job.toml:{line}: path.rapid_speed_mm_s")),
        "{e}"
    );
}

#[test]
fn program_with_start_point_names_the_key_and_line() {
    let text = gcode_job_text().replace(
        "program = \"paper-case.nc\"",
        "program = \"paper-case.nc\"\nstart_mm = [1442.44, 0.0, 304.07]",
    );
    let file = scratch("both", &text, &[]);
    let e = Job::load(&file).unwrap_err().to_string();
    let line = line_of(&text, "start_mm");
    assert!(
        e.contains(&format!("job.toml:{line}: path.start_mm")),
        "{e}"
    );
    assert!(e.contains("path.program"), "{e}");
}

#[test]
fn missing_program_file_is_a_clear_error() {
    let text = gcode_job_text().replace("\"paper-case.nc\"", "\"no-such-program.nc\"");
    let file = scratch("missing", &text, &[]);
    let e = Job::load(&file).unwrap_err().to_string();
    let line = line_of(&text, "program =");
    assert!(e.contains(&format!("job.toml:{line}: path.program")), "{e}");
    assert!(
        e.contains("no-such-program.nc") && e.contains("cannot read"),
        "{e}"
    );
}
