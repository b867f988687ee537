//! Nominal tool–stock engagement: the s-range [s_in, s_out] and axial depth where the nominal cylinder tool meets
//! the stock box, against hand-computed values (vertical tool at half immersion, tilted tools entering a face),
//! and the job errors of the cutter's check (`checks::check_job`: tool never meets the stock, cut beyond the flutes
//! or the sliced band).

use std::path::{Path, PathBuf};

use cutter_proc::checks::check_job;
use cutter_proc::engagement::{nominal_engagement, Engagement};
use job::{Job, JobError, JobSource};

/// The optimiser's folder, where the shipped jobs are (`jobs/`).
fn optimiser_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../optimiser-proc")
}

fn paper_text() -> String {
    std::fs::read_to_string(optimiser_dir().join("jobs/paper-case.toml")).unwrap()
}

/// The paper-case text with the line of each given key replaced by `key = value` (removed for an empty value);
/// every key must be in the file.
fn edited(edits: &[(&str, &str)]) -> String {
    let mut out = String::new();
    let mut used = vec![false; edits.len()];
    for line in paper_text().lines() {
        let hit = edits
            .iter()
            .position(|(k, _)| line.trim_start().starts_with(&format!("{k} ")));
        match hit {
            Some(i) => {
                used[i] = true;
                if !edits[i].1.is_empty() {
                    out.push_str(&format!("{} = {}\n", edits[i].0, edits[i].1));
                }
            }
            None => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    assert!(used.iter().all(|u| *u), "an edited key is not in the file");
    out
}

fn parse(text: &str) -> (Job, JobSource) {
    let src = JobSource {
        file: "test-job.toml".into(),
        text: text.to_string(),
    };
    let job = Job::parse(&src).unwrap();
    (job, src)
}

fn engagement_of(text: &str) -> Option<Engagement> {
    let (job, src) = parse(text);
    nominal_engagement(&job, &job.trajectory(&src).unwrap())
}

fn line_of(text: &str, prefix: &str) -> usize {
    text.lines()
        .position(|l| l.trim_start().starts_with(prefix))
        .unwrap()
        + 1
}

fn assert_close(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: {got} vs hand value {want} (tol {tol})"
    );
}

/// Paper case: block x ∈ [1457.44, 1517.44] mm, y ≤ 0, top 306.07; pass at y = 0, z = 304.07 from x = 1442.44.
/// The D10 tool (R = 5) touches when its centre is within 5 mm of the block in x: x ∈ [1452.44, 1522.44],
/// i.e. s ∈ [10, 80] mm; depth = 306.07 − 304.07 = 2 mm.
#[test]
fn paper_case_engages_from_10_to_80_mm_at_2_mm_depth() {
    let (job, src) = Job::load(&optimiser_dir().join("jobs/paper-case.toml")).unwrap();
    let traj = job.trajectory(&src).unwrap();
    let e = check_job(&job, &src).unwrap().engagement;
    assert_close("s_in", e.s_in, 0.010, 1e-9);
    assert_close("s_out", e.s_out, 0.080, 1e-9);
    assert_close("depth", e.max_depth_m, 0.002, 1e-9);
    assert_eq!(nominal_engagement(&job, &traj), Some(e));
}

/// The G-code version of the paper case is the same pass: same engagement.
#[test]
fn paper_case_gcode_job_engages_like_the_straight_job() {
    let (job, src) = Job::load(&optimiser_dir().join("jobs/paper-case-gcode.toml")).unwrap();
    let e = check_job(&job, &src).unwrap().engagement;
    assert_close("s_in", e.s_in, 0.010, 1e-8);
    assert_close("s_out", e.s_out, 0.080, 1e-8);
    assert_close("depth", e.max_depth_m, 0.002, 1e-9);
}

/// Short coupling job: block x ∈ [1457.44, 1463.44], pass from x = 1450.44 to 1470.44: centre within 5 mm
/// for x ∈ [1452.44, 1468.44] → s ∈ [2, 18] mm, depth 2 mm.
#[test]
fn short_coupling_job_engages_from_2_to_18_mm() {
    let (job, src) = Job::load(&optimiser_dir().join("../tests/jobs/short.toml")).unwrap();
    let e = check_job(&job, &src).unwrap().engagement;
    assert_close("s_in", e.s_in, 0.002, 1e-9);
    assert_close("s_out", e.s_out, 0.018, 1e-9);
    assert_close("depth", e.max_depth_m, 0.002, 1e-9);
}

/// Off-centre pass: the tool centre at y = 3 mm (outside the block y ≤ 0) still cuts 2 mm of radial depth;
/// in x it touches when the centre is within √(5² − 3²) = 4 mm of the block corner edge: s ∈ [11, 79] mm.
#[test]
fn off_centre_pass_enters_at_the_corner_circle() {
    let e = engagement_of(&edited(&[
        ("start_mm", "[1442.44, 3.0, 304.07]"),
        ("end_mm", "[1532.44, 3.0, 304.07]"),
    ]))
    .unwrap();
    assert_close("s_in", e.s_in, 0.011, 1e-9);
    assert_close("s_out", e.s_out, 0.079, 1e-9);
    assert_close("depth", e.max_depth_m, 0.002, 1e-9);
    // Centre 5.01 mm off the face y = 0: the tool never reaches it.
    let touch = engagement_of(&edited(&[
        ("start_mm", "[1442.44, 5.01, 304.07]"),
        ("end_mm", "[1532.44, 5.01, 304.07]"),
    ]));
    assert_eq!(touch, None);
}

#[test]
fn path_above_the_stock_never_engages() {
    // Tip at 306.1 mm, 0.03 mm above the top 306.07.
    let e = engagement_of(&edited(&[
        ("start_mm", "[1442.44, 0.0, 306.1]"),
        ("end_mm", "[1532.44, 0.0, 306.1]"),
    ]));
    assert_eq!(e, None);
}

/// A pass inside the block from end to end: s_in = 0, s_out = L = 40 mm, depth = 306.07 − 301.07 = 5 mm.
#[test]
fn path_fully_inside_engages_from_the_start() {
    let e = engagement_of(&edited(&[
        ("start_mm", "[1467.44, -20.0, 301.07]"),
        ("end_mm", "[1507.44, -20.0, 301.07]"),
        ("sliced_height_mm", "6.0"),
    ]))
    .unwrap();
    assert_eq!(e.s_in, 0.0);
    assert_close("s_out", e.s_out, 0.040, 1e-12);
    assert_close("depth", e.max_depth_m, 0.005, 1e-9);
}

/// Tool axis tilted by θ = 30° in the xz plane, a = (sin θ, 0, −cos θ) (spindle on the −x side), R = 5 mm,
/// block x ∈ [100, 300], y ∈ [−100, 100], z ∈ [−50, 0] mm, pass at y = 0, z = −4 from x = 80 to 120.
/// - Depth: the slice at height u is a disk centred at z = −4 + u cos θ whose lowest point is R sin θ below
///   its centre; it meets z ≤ 0 up to u = (4 + R sin θ)/cos θ = 6.5/cos 30° = 7.5056 mm.
/// - Entry: the tool's largest x is at the tip rim, x_tip + R cos θ (z = −4 + R sin θ = −1.5, in the block):
///   x_tip = 100 − 4.3301 → s_in = 20 − 5 cos 30° = 15.6699 mm.
#[test]
fn tilted_tool_leaning_back_enters_with_its_tip_rim() {
    let (th, r) = (30f64.to_radians(), 5.0);
    let e = engagement_of(&edited(&[
        ("min_mm", "[100.0, -100.0, -50.0]"),
        ("max_mm", "[300.0, 100.0, 0.0]"),
        ("start_mm", "[80.0, 0.0, -4.0]"),
        ("end_mm", "[120.0, 0.0, -4.0]"),
        ("tool_axis", &format!("[{}, 0.0, {}]", th.sin(), -th.cos())),
        ("sliced_height_mm", "8.0"),
    ]))
    .unwrap();
    assert_close("s_in", e.s_in * 1e3, 20.0 - r * th.cos(), 1e-6);
    assert_close("s_out", e.s_out, 0.040, 1e-12);
    assert_close(
        "depth",
        e.max_depth_m * 1e3,
        (4.0 + r * th.sin()) / th.cos(),
        1e-6,
    );
}

/// Same block and pass, axis a = (−sin θ, 0, −cos θ): the spindle leans forward, so the side of the tool
/// higher up reaches the face first. On the cylinder, x = x_tip + u sin θ + R cos φ cos θ and
/// z = −4 + u cos θ − R cos φ sin θ ≤ 0; the largest x is x_tip + 4 tan θ + R / cos θ = x_tip + 8.0829 mm
/// (φ = 0, u = 7.5056 mm): s_in = 20 − 8.0829 = 11.9171 mm. Depth as above.
#[test]
fn tilted_tool_leaning_forward_enters_with_its_flank() {
    let (th, r) = (30f64.to_radians(), 5.0);
    let e = engagement_of(&edited(&[
        ("min_mm", "[100.0, -100.0, -50.0]"),
        ("max_mm", "[300.0, 100.0, 0.0]"),
        ("start_mm", "[80.0, 0.0, -4.0]"),
        ("end_mm", "[120.0, 0.0, -4.0]"),
        ("tool_axis", &format!("[{}, 0.0, {}]", -th.sin(), -th.cos())),
        ("sliced_height_mm", "8.0"),
    ]))
    .unwrap();
    let reach = 4.0 * th.tan() + r / th.cos();
    assert_close("s_in", e.s_in * 1e3, 20.0 - reach, 1e-6);
    assert_close("s_out", e.s_out, 0.040, 1e-12);
    assert_close(
        "depth",
        e.max_depth_m * 1e3,
        (4.0 + r * th.sin()) / th.cos(),
        1e-6,
    );
}

/// Horizontal tool (a = +x, spindle on the −x side) plunging along x into the face x = 100 of the same block at
/// z = −10: the tool's end face reaches the block at x_tip = 100 → s_in = 20 mm; the depth (along −a, i.e.
/// towards −x) grows to x_tip − 100 = 20 mm at the path end, below the 25 mm flutes.
#[test]
fn horizontal_tool_plunging_into_a_face() {
    let e = engagement_of(&edited(&[
        ("min_mm", "[100.0, -100.0, -50.0]"),
        ("max_mm", "[300.0, 100.0, 0.0]"),
        ("start_mm", "[80.0, 0.0, -10.0]"),
        ("end_mm", "[120.0, 0.0, -10.0]"),
        ("tool_axis", "[1.0, 0.0, 0.0]"),
        ("sliced_height_mm", "24.0"),
    ]))
    .unwrap();
    assert_close("s_in", e.s_in, 0.020, 1e-9);
    assert_close("s_out", e.s_out, 0.040, 1e-12);
    assert_close("depth", e.max_depth_m, 0.020, 1e-9);
}

fn invalid_parts(e: JobError) -> (usize, String, String, String) {
    match e {
        JobError::Invalid {
            line,
            key,
            value,
            allowed,
            ..
        } => (line, key, value, allowed),
        other => panic!("expected an Invalid job error, got {other}"),
    }
}

#[test]
fn check_refuses_a_path_that_never_meets_the_stock() {
    let text = edited(&[
        ("start_mm", "[1442.44, 0.0, 310.0]"),
        ("end_mm", "[1532.44, 0.0, 310.0]"),
    ]);
    let (job, src) = parse(&text);
    let err = check_job(&job, &src).unwrap_err();
    let msg = err.to_string();
    let (line, key, value, _) = invalid_parts(err);
    assert_eq!(key, "path.start_mm");
    assert_eq!(line, line_of(&text, "start_mm"));
    assert!(value.contains("never meets the stock"), "{msg}");
    assert!(msg.starts_with("test-job.toml:"), "{msg}");
}

#[test]
fn check_refuses_a_cut_deeper_than_the_flutes() {
    // Flutes of 1.5 mm (sliced band 1 mm) against the 2 mm cut.
    let text = edited(&[("flute_length_mm", "1.5"), ("sliced_height_mm", "1.0")]);
    let (job, src) = parse(&text);
    let err = check_job(&job, &src).unwrap_err();
    let msg = err.to_string();
    let (line, key, value, allowed) = invalid_parts(err);
    assert_eq!(key, "tool.flute_length_mm");
    assert_eq!(line, line_of(&text, "flute_length_mm"));
    assert_eq!(value, "1.5");
    assert!(allowed.contains("2.0000 mm"), "{msg}");
}

#[test]
fn check_refuses_a_cut_beyond_the_sliced_band() {
    let text = edited(&[("sliced_height_mm", "1.5")]);
    let (job, src) = parse(&text);
    let err = check_job(&job, &src).unwrap_err();
    let msg = err.to_string();
    let (line, key, value, allowed) = invalid_parts(err);
    assert_eq!(key, "cutting.sliced_height_mm");
    assert_eq!(line, line_of(&text, "sliced_height_mm"));
    assert_eq!(value, "1.5");
    assert!(
        allowed.contains("2.0000 mm") && allowed.contains("1.5000 mm"),
        "{msg}"
    );
    // Without the key the cutter's default band (depth + 0.5 mm) covers the cut.
    let (job, src) = parse(&edited(&[("sliced_height_mm", "")]));
    let e = check_job(&job, &src).unwrap().engagement;
    assert_close("depth", e.max_depth_m, 0.002, 1e-9);
}
