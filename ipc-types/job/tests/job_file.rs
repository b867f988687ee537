//! The job file: values converted to SI, every refusal located (file:line, key, value, allowed), the program
//! read at load time and placed in the world by the program frame.

mod common;

use common::{line, program_job, src, SAMPLE};
use job::{Job, JobError};

#[test]
fn sample_parses_and_converts() {
    let job = Job::parse(&src(SAMPLE)).expect("valid job");
    assert_eq!(job.flutes(), 2);
    assert!((job.feed_rate() - 0.0375).abs() < 1e-12);
    assert!((job.spindle_speed() - 11250.0 * std::f64::consts::PI / 30.0).abs() < 1e-9);
    let (a, b) = job.path_endpoints();
    assert_eq!((a, b), ([1.34, 0.005, 0.328], [1.46, 0.005, 0.328]));
    assert_eq!(job.tool_axis(), [0.0, 0.0, -1.0]);
}

#[test]
fn negative_feed_names_key_and_line() {
    let text = SAMPLE.replace("feed_per_tooth_mm = 0.1", "feed_per_tooth_mm = -0.1");
    let e = Job::parse(&src(&text)).unwrap_err().to_string();
    let line = line(&text, "feed_per_tooth_mm");
    assert!(e.contains("cutting.feed_per_tooth_mm"), "{e}");
    assert!(e.contains(&format!("job.toml:{line}:")), "{e}");
    assert!(e.contains("-0.1"), "{e}");
}

#[test]
fn unknown_key_names_line() {
    let text = SAMPLE.replace("helix_deg = 30.0", "helix_deg = 30.0\nhelix_angle = 3");
    let e = Job::parse(&src(&text)).unwrap_err().to_string();
    let line = text
        .lines()
        .position(|l| l.starts_with("helix_angle"))
        .unwrap()
        + 1;
    assert!(e.contains("helix_angle"), "{e}");
    assert!(e.contains(&format!("job.toml:{line}:")), "{e}");
}

#[test]
fn wrong_type_names_key_and_line() {
    let text = SAMPLE.replace("feed_per_tooth_mm = 0.1", "feed_per_tooth_mm = \"abc\"");
    let e = Job::parse(&src(&text)).unwrap_err().to_string();
    let line = line(&text, "feed_per_tooth_mm");
    assert!(
        e.contains(&format!(
            "job.toml:{line}: cutting.feed_per_tooth_mm: invalid type"
        )),
        "{e}"
    );
}

#[test]
fn missing_field_is_named() {
    let text = SAMPLE.replace("axial_slices = 16\n", "");
    let e = Job::parse(&src(&text)).unwrap_err().to_string();
    assert!(e.contains("axial_slices"), "{e}");
    assert!(e.starts_with("job.toml:"), "{e}");
}

#[test]
fn program_frame_round_trip() {
    // A rolled, pitched and yawed frame: world → program → world is the identity, and a hand value:
    // yaw 90° alone maps world (o + (0, 1, 0) m) to program (1, 0, 0) m.
    let job = |rpy: [f64; 3], name: &str| {
        let path = format!(
            "program = \"p.nc\"\nprogram_origin_mm = [1000.0, -200.0, 300.0]\n\
             program_rpy_deg = {rpy:?}\ntool_axis = [0.0, 0.0, -1.0]\n"
        );
        Job::parse(&program_job(name, &path, &[("p.nc", "G1 X1 F100\n")])).expect("valid job")
    };
    let p = job([20.0, -35.0, 130.0], "rpy");
    let w = [1.2, 0.3, -0.4];
    let back = p.world_point(p.program_point(w));
    for i in 0..3 {
        assert!((back[i] - w[i]).abs() < 1e-14, "{back:?}");
    }
    let q = job([0.0, 0.0, 90.0], "yaw90").program_point([1.0, 0.8, 0.3]);
    for (i, hand) in [1.0, 0.0, 0.0].iter().enumerate() {
        assert!((q[i] - hand).abs() < 1e-14, "{q:?}");
    }
}

#[test]
fn program_endpoints_in_the_world() {
    // Program frame at (1000, 0, 300) mm, yawed by 90°: program +x = world +y, program +y = world −x.
    // Rapid approach (dropped), a line, a half circle G3 of radius 5 mm about (10, 5) in program coordinates.
    let nc = "G21 G90\nG0 X0 Y0 Z0\nG1 X10. F600\nG3 X10. Y10. I0 J5.\nG0 Z20.\n";
    let src = program_job(
        "yaw",
        "program = \"p.nc\"\nprogram_origin_mm = [1000.0, 0.0, 300.0]\n\
         program_rpy_deg = [0.0, 0.0, 90.0]\ntool_axis = [0.0, 0.0, -1.0]\n",
        &[("p.nc", nc)],
    );
    let job = Job::parse(&src).expect("valid program job");
    let (a, b) = job.path_endpoints();
    // Hand values: (0, 0, 0) → (1.000, 0, 0.300); (10, 10, 0) mm → (1.000 − 0.010, 0.010, 0.300).
    for (got, hand) in [(a, [1.0, 0.0, 0.3]), (b, [0.99, 0.01, 0.3])] {
        for i in 0..3 {
            assert!((got[i] - hand[i]).abs() < 1e-12, "{got:?} vs {hand:?}");
        }
    }
    let pts = job.path_points();
    // 2 line ends + 180 one-degree arc steps.
    assert_eq!(pts.len(), 2 + 180);
    // The arc's apex, program (15, 5) mm, is the world point of largest y: 0.015 m.
    let ymax = pts.iter().map(|p| p[1]).fold(f64::MIN, f64::max);
    assert!((ymax - 0.015).abs() < 1e-12, "{ymax}");
    // pts[1..] lie on the arc: 5 mm from the image of its centre, program (10, 5) → world (0.995, 0.010).
    for p in &pts[1..] {
        let r = ((p[0] - 0.995).powi(2) + (p[1] - 0.010).powi(2)).sqrt();
        assert!(
            (r - 0.005).abs() < 1e-12 && (p[2] - 0.3).abs() < 1e-12,
            "{p:?}"
        );
    }
}

#[test]
fn program_and_start_point_are_exclusive() {
    let path = "program = \"p.nc\"\nend_mm = [1460.0, 5.0, 328.0]\ntool_axis = [0.0, 0.0, -1.0]\n";
    let src = program_job("both", path, &[("p.nc", "G1 X1 F100\n")]);
    let e = Job::parse(&src).unwrap_err().to_string();
    let l = line(&src.text, "end_mm");
    assert!(e.contains(&format!("job.toml:{l}: path.end_mm")), "{e}");
    assert!(e.contains("absent when path.program is given"), "{e}");
}

#[test]
fn straight_path_needs_its_points() {
    let text = SAMPLE.replace("start_mm = [1340.0, 5.0, 328.0]\n", "");
    let e = Job::parse(&src(&text)).unwrap_err().to_string();
    let l = line(&text, "[path]");
    assert!(e.contains(&format!("job.toml:{l}: path.start_mm")), "{e}");
    assert!(e.contains("path.program"), "{e}");
    let text = SAMPLE.replace("tool_axis", "program_rpy_deg = [0.0, 0.0, 1.0]\ntool_axis");
    let e = Job::parse(&src(&text)).unwrap_err().to_string();
    let l = line(&text, "program_rpy_deg");
    assert!(
        e.contains(&format!("job.toml:{l}: path.program_rpy_deg")),
        "{e}"
    );
}

#[test]
fn program_errors_name_file_and_line() {
    let path = "program = \"p.nc\"\ntool_axis = [0.0, 0.0, -1.0]\n";
    let src = program_job("bad", path, &[("p.nc", "G21\n(ok)\nG1 X1 F100 A3\n")]);
    match Job::parse(&src).unwrap_err() {
        JobError::Parse {
            file,
            line,
            message,
        } => {
            assert!(
                file.ends_with("p.nc") && line == 3 && message.contains("A3"),
                "{file}:{line}: {message}"
            );
        }
        e => panic!("expected a G-code parse error, got {e}"),
    }
    let src = program_job("none", path, &[("p.nc", "G21\nG0 X1\n")]);
    let e = Job::parse(&src).unwrap_err().to_string();
    assert!(e.contains("path.program") && e.contains("feed move"), "{e}");
    let src = program_job("absent", path, &[]);
    let e = Job::parse(&src).unwrap_err().to_string();
    let l = line(&src.text, "program");
    assert!(
        e.contains(&format!(":{l}: path.program")) && e.contains("p.nc"),
        "{e}"
    );
}

#[test]
fn pitch_sum_checked() {
    let text = SAMPLE.replace("[170.0, 190.0]", "[170.0, 180.0]");
    let e = Job::parse(&src(&text)).unwrap_err().to_string();
    assert!(e.contains("tool.pitch_deg") && e.contains("360"), "{e}");
}

/// A fresh scratch folder for one test.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("ipc-job-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn tiny_dt_is_refused_before_sampling_at_its_line() {
    let text = SAMPLE.replace("dt_s = 1e-4", "dt_s = 1e-8");
    let s = src(&text);
    let job = Job::parse(&s).expect("dt is in range");
    let t0 = std::time::Instant::now();
    let e = job.trajectory(&s).unwrap_err().to_string();
    assert!(
        t0.elapsed().as_secs_f64() < 5.0,
        "the check must not sample"
    );
    let line = line(&text, "dt_s");
    assert!(
        e.contains(&format!("job.toml:{line}: simulation.dt_s = ")),
        "{e}"
    );
    assert!(e.contains(&job::MAX_STEPS.to_string()), "{e}");
    // The bundled step is well inside the cap.
    let ok = src(SAMPLE);
    let job = Job::parse(&ok).unwrap();
    let traj = job.trajectory(&ok).unwrap();
    assert!(job.steps(&traj) < job::MAX_STEPS / 100);
}

#[test]
fn tiny_feed_is_refused_at_the_feed() {
    let text = SAMPLE.replace("feed_per_tooth_mm = 0.1", "feed_per_tooth_mm = 1e-5");
    let s = src(&text);
    let job = Job::parse(&s).expect("feed is in range");
    let e = job.trajectory(&s).unwrap_err().to_string();
    let line = line(&text, "feed_per_tooth_mm");
    assert!(
        e.contains(&format!("job.toml:{line}: cutting.feed_per_tooth_mm = ")),
        "{e}"
    );
}

#[test]
fn a_folder_as_job_file_is_refused_as_such() {
    let dir = scratch("folder-job");
    let e = Job::load(&dir).unwrap_err().to_string();
    assert!(e.contains("is a directory"), "{e}");
}

#[test]
fn non_utf8_job_file_names_the_line_of_the_bad_byte() {
    let dir = scratch("latin1-job");
    let file = dir.join("job.toml");
    let mut bytes = SAMPLE.as_bytes().to_vec();
    let at = SAMPLE.find("# ").unwrap_or(SAMPLE.find("[tool]").unwrap());
    bytes.splice(at..at, b"# caf\xe9\n".iter().copied());
    std::fs::write(&file, &bytes).unwrap();
    let e = Job::load(&file).unwrap_err().to_string();
    let line = SAMPLE[..at].matches('\n').count() + 1;
    assert!(
        e.contains(&format!("job.toml:{line}: invalid UTF-8")),
        "{e}"
    );
}

#[test]
fn tiny_program_feed_names_the_f_word_line() {
    let path = "program = \"p.nc\"\ntool_axis = [0.0, 0.0, -1.0]\nprogram_origin_mm = [1340.0, 5.0, 328.0]\n";
    let src = program_job(
        "tiny-f",
        path,
        &[(
            "p.nc",
            "G21 G90\nG0 X0 Y0 Z0\nG1 X1 F100\nG1 X90 F0.001\nM30\n",
        )],
    );
    let job = Job::parse(&src).expect("program parses");
    let e = job.trajectory(&src).unwrap_err().to_string();
    assert!(e.contains("p.nc:4:"), "{e}");
    assert!(!e.contains("dt"), "{e}");
}

#[test]
fn the_line_search_is_read_and_a_bad_one_named_with_its_values() {
    let good = format!("{SAMPLE}\n[compensation]\nline_search = \"secant\"\n");
    let job = Job::parse(&src(&good)).expect("valid job");
    assert_eq!(
        job.compensation.as_ref().and_then(|c| c.line_search),
        Some(job::LineSearch::Secant)
    );
    let bad = format!("{SAMPLE}\n[compensation]\nline_search = \"golden\"\n");
    let e = Job::parse(&src(&bad)).unwrap_err().to_string();
    let line = line(&bad, "line_search");
    assert!(e.contains(&format!("job.toml:{line}:")), "{e}");
    assert!(
        e.contains("golden") && e.contains("halving") && e.contains("secant"),
        "{e}"
    );
}
