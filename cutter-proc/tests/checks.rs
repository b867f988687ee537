//! The cutter's own check of a job (`checks::check_job`) and what the cutter reports with Ready: the paper
//! case passes with its engagement s ∈ [10, 80] mm at 2 mm depth; a job whose stock is moved away from the path
//! is refused at the path key and line.

use std::path::{Path, PathBuf};

use cutter_proc::checks::check_job;
use cutter_proc::engagement::nominal_engagement;
use cutter_proc::node::CutterLoop;
use cutter_proc::setup::engine_from_job;
use ipc_types::StepLoop;
use job::{Engine, Job, JobError, JobSource};

fn paper_case() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../optimiser-proc/jobs/paper-case.toml")
}

fn assert_close(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: {got} vs hand value {want} (tol {tol})"
    );
}

/// Paper case: the D10 tool meets the block x ∈ [1457.44, 1517.44] mm from s = 10 mm to s = 80 mm of the
/// 90 mm pass, 2 mm deep (hand values as in `engagement.rs`); sampled at ⌈L/h⌉ + 1 abscissae with h ≤ 0.1 mm:
/// 901, or 902 where L/h rounds up past 900.
#[test]
fn paper_case_passes_the_check_with_its_engagement() {
    let (job, src) = Job::load(&paper_case()).unwrap();
    let check = check_job(&job, &src).unwrap();
    let e = check.engagement;
    assert_close("s_in", e.s_in, 0.010, 1e-9);
    assert_close("s_out", e.s_out, 0.080, 1e-9);
    assert_close("depth", e.max_depth_m, 0.002, 1e-9);
    assert!(
        (901..=902).contains(&check.checked_samples),
        "{} samples",
        check.checked_samples
    );
    // The same function on the same trajectory as the optimiser's nominal one: bit-identical.
    let traj = job.trajectory(&src).unwrap();
    assert_eq!(nominal_engagement(&job, &traj), Some(e));
}

/// The Ready report of the step loop carries the check: [s_in, s_out, depth] bit for bit.
#[test]
fn ready_report_carries_the_engagement_of_the_check() {
    let (job, src) = Job::load(&paper_case()).unwrap();
    let check = check_job(&job, &src).unwrap();
    let engine = engine_from_job(&job, Engine::Analytic).unwrap();
    let lp = CutterLoop::new(engine, check);
    let r = lp.ready_report();
    let e = check.engagement;
    assert_eq!(r.checked_samples, check.checked_samples);
    assert_eq!(r.engagement, Some([e.s_in, e.s_out, e.max_depth_m]));
}

/// Stock moved 500 mm along +x, away from the pass: the tool never meets it; the error names the path key and
/// its line in the job file.
#[test]
fn stock_away_from_the_path_is_refused_at_the_path_key() {
    let text = std::fs::read_to_string(paper_case()).unwrap();
    let moved = text
        .replace(
            "min_mm = [1457.44, -50.0, 284.07]",
            "min_mm = [1957.44, -50.0, 284.07]",
        )
        .replace(
            "max_mm = [1517.44, 0.0, 306.07]",
            "max_mm = [2017.44, 0.0, 306.07]",
        );
    assert_ne!(moved, text, "the stock lines of paper-case.toml changed");
    let src = JobSource {
        file: "moved-stock.toml".into(),
        text: moved.clone(),
    };
    let job = Job::parse(&src).unwrap();
    let err = check_job(&job, &src).unwrap_err();
    let msg = err.to_string();
    let start_line = moved
        .lines()
        .position(|l| l.trim_start().starts_with("start_mm"))
        .unwrap()
        + 1;
    match err {
        JobError::Invalid {
            file,
            line,
            key,
            value,
            ..
        } => {
            assert_eq!(file, "moved-stock.toml");
            assert_eq!(key, "path.start_mm");
            assert_eq!(line, start_line);
            assert!(value.contains("never meets the stock"), "{msg}");
        }
        other => panic!("expected an Invalid job error, got {other}"),
    }
    assert!(
        msg.starts_with(&format!("moved-stock.toml:{start_line}: path.start_mm")),
        "{msg}"
    );
}
