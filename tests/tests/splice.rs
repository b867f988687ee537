//! A run that rejoins its reference is stopped there and the reference's rest spliced in
//! (`optimiser_proc::workflow::resim::Join`): a feedrate level on the short paper-case pass (flexible robot,
//! dexel cutter), followed by 60 mm of air. The level shifts every later step in time. Nothing is measured
//! after the cut, so the run may rejoin within the air tolerance: against a full run of the same trajectory the
//! spliced run has exactly the same metrics (every station is before the splice), its steps up to the splice
//! bit for bit, and after it the reference's, shifted in time, within the air tolerance (plus the interpolation
//! between the two time grids). Its CSVs end with the reference's rows, renumbered.
//!
//! Before a later cut the tolerance is the rejoin tolerance (0.1 µm): a two-pass program whose first pass's
//! nodes move (no time shift), 6 s of air, a second pass out of the tool's reach: spliced in the air, every
//! step of the second pass within twice the tolerance of the full run's. Not spliced: a second pass through
//! the changed part (the stock differs there), or a time-shifted run (a feedrate level) before a later cut.

use cosim_tests::*;
use job::Stage;
use optimiser_proc::metrics::ErrorSample;
use optimiser_proc::workflow::resim::{first_difference, AIR_TOLERANCE, REJOIN_TOLERANCE};

/// The short job with its pass extended by 60 mm of air.
fn long_tail_job(dir: &std::path::Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(job("tests/jobs/short.toml")).unwrap();
    let text = text.replace(
        "end_mm = [1470.44, 0.0, 304.07]",
        "end_mm = [1530.44, 0.0, 304.07]",
    );
    assert!(text.contains("1530.44"));
    let p = dir.join("long-tail.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// The error of `samples` at time `t`, linearly interpolated.
fn at(samples: &[ErrorSample], t: f64) -> nalgebra::Vector3<f64> {
    let j = samples
        .partition_point(|r| r.t <= t)
        .clamp(1, samples.len() - 1);
    let (a, b) = (&samples[j - 1], &samples[j]);
    a.error + (b.error - a.error) * ((t - a.t) / (b.t - a.t))
}

/// The largest ‖e_spliced − e_full‖ over the spliced run's steps, the full run interpolated at their times (the
/// spliced steps after the splice are the reference's, off the run's time grid).
fn largest_difference(spliced: &[ErrorSample], full: &[ErrorSample]) -> f64 {
    let t_end = full.last().unwrap().t;
    spliced
        .iter()
        .filter(|r| r.t <= t_end)
        .map(|r| (r.error - at(full, r.t)).norm())
        .fold(0.0, f64::max)
}

#[test]
fn a_spliced_run_matches_the_full_run_within_the_tolerance() {
    let out = scratch("splice");
    let jp = long_tail_job(&out);
    let mut set = InprocSet::start(&jp, "flexible", "dexel").unwrap();
    let params = optimiser_proc::workflow::WorkflowParams::from_job(&set.job);
    let traj = set.trajectory.clone();
    let dt = set.job.dt();
    let v = set.job.feed_rate();
    let mut changed = traj.clone();
    changed
        .set_overlays(&[trajectory::Overlay::inside(9e-3, 15e-3, 0.8 * v)])
        .unwrap();
    let k0 = first_difference(&traj, &changed, dt).unwrap().unwrap();
    let (spliced, log, full) = {
        let mut wf = set.workflow(&out, params);
        let initial = wf.initial(&traj).unwrap();
        wf.set_reference(&initial, &[k0 - 100]).unwrap();
        let spliced = wf.run_trajectory(&changed, Stage::Optimised, 1).unwrap();
        let log = wf.summary.runs.last().unwrap().clone();
        wf.reference = None;
        let full = wf.run_trajectory(&changed, Stage::Optimised, 2).unwrap();
        (spliced, log, full)
    };
    set.finish().unwrap();
    let cut_end = full.samples.iter().rev().find(|r| r.in_cut).unwrap().s;
    println!(
        "joined at {:?} mm (cut ends at {:.1} mm, path {:.1} mm); accumulated {} / {} mm², cord {} / {} µm",
        log.joined_at_mm,
        cut_end * 1e3,
        full.samples.last().unwrap().s * 1e3,
        spliced.metrics.accumulated_error_mm2,
        full.metrics.accumulated_error_mm2,
        spliced.metrics.cord_error_um,
        full.metrics.cord_error_um
    );
    let joined = log.joined_at_mm.expect("the run rejoined its reference") * 1e-3;
    assert!(joined > cut_end && joined < full.samples.last().unwrap().s - 1e-3);
    assert!(spliced.samples.len().abs_diff(full.samples.len()) <= 1);
    assert_eq!(
        spliced.metrics, full.metrics,
        "nothing measured after the splice"
    );
    let k = spliced.samples.partition_point(|r| r.s < joined);
    assert!(
        spliced.samples[..k] == full.samples[..k],
        "bit for bit before the splice"
    );
    // Every spliced step against the full run at the same time.
    let worst = largest_difference(&spliced.samples, &full.samples);
    println!("largest error difference {worst:.3e} m");
    assert!(worst <= 1.2 * AIR_TOLERANCE, "{worst:e} m");
    // Its CSVs end with the reference's rows, renumbered and shifted in time.
    let rows = |p: &std::path::Path| std::fs::read_to_string(p).unwrap().lines().count();
    assert!(rows(&spliced.files.tcp_csv).abs_diff(rows(&full.files.tcp_csv)) <= 1);
    let last = std::fs::read_to_string(&spliced.files.tcp_csv).unwrap();
    let last = last.lines().last().unwrap().to_string();
    let step: usize = last.split(',').next().unwrap().parse().unwrap();
    assert_eq!(step + 1, spliced.samples.len(), "TCP rows renumbered");
}

/// A two-pass G-code job: pass 1 over the block's edge (the short case's), 60 mm of air at 10 mm/s (6 s: the
/// robot's vibration dies out to well below the rejoin tolerance), then pass 2 `second` (program words).
fn two_pass_job(dir: &std::path::Path, second: &str) -> std::path::PathBuf {
    let nc = format!(
        "%\nO1003 (TWO PASSES WITH A LONG AIR MOVE)\nN10 G21 G90 G17 G94\nN20 S11250 M3\nN30 G0 X0. Y7. Z5.\n\
         N40 G0 Z-2.\nN50 G1 Y-13. F2250.\nN60 G1 Y-73. F600.\nN70 G0 Z5.\n{second}\nN200 G0 Z5.\nN210 M30\n%\n"
    );
    std::fs::write(dir.join("two-pass.nc"), nc).unwrap();
    let text = std::fs::read_to_string(job("tests/jobs/short-gcode.toml")).unwrap();
    let text = text
        .replace("program = \"short.nc\"", "program = \"two-pass.nc\"")
        .replace("sliced_height_mm = 2.5", "sliced_height_mm = 4.5");
    assert!(text.contains("two-pass.nc") && text.contains("= 4.5"));
    let p = dir.join("two-pass.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// The initial run as reference (a checkpoint just before the change), then a change in pass 1 — a feedrate
/// level if `shifted`, else node displacements — run against it and without it: (spliced, its log, full).
fn change_in_first_pass(
    jp: &std::path::Path,
    out: &std::path::Path,
    shifted: bool,
) -> (
    optimiser_proc::workflow::Simulated,
    optimiser_proc::workflow::summary::RunLog,
    optimiser_proc::workflow::Simulated,
) {
    let mut set = InprocSet::start(jp, "flexible", "dexel").unwrap();
    let params = optimiser_proc::workflow::WorkflowParams::from_job(&set.job);
    let traj = set.trajectory.clone();
    let dt = set.job.dt();
    let v = set.job.feed_rate();
    let mut changed = traj.clone();
    if shifted {
        // Pass 1 cuts from s ≈ 2 to 18 mm (its slow-down to the air feed begins at 17.5 mm): a level inside.
        changed
            .set_overlays(&[trajectory::Overlay::inside(8e-3, 14e-3, 0.8 * v)])
            .unwrap();
    } else {
        // The nodes of pass 1's cut moved 20 µm across the feed (what a compensation does): no time shift.
        let s = changed.path.node_abscissae().to_vec();
        let mut d = changed.path.node_displacements().to_vec();
        for (x, si) in d.iter_mut().zip(&s) {
            if (8e-3..=14e-3).contains(si) {
                x.y += 20e-6;
            }
        }
        changed.path.set_node_displacements(&d).unwrap();
    }
    let k0 = first_difference(&traj, &changed, dt).unwrap().unwrap();
    let r = {
        let mut wf = set.workflow(out, params);
        let initial = wf.initial(&traj).unwrap();
        wf.set_reference(&initial, &[k0 - 100]).unwrap();
        let spliced = wf.run_trajectory(&changed, Stage::Optimised, 1).unwrap();
        let log = wf.summary.runs.last().unwrap().clone();
        wf.reference = None;
        let full = wf.run_trajectory(&changed, Stage::Optimised, 2).unwrap();
        (spliced, log, full)
    };
    set.finish().unwrap();
    r
}

#[test]
fn a_run_rejoined_before_a_later_pass_is_spliced_within_the_tolerance() {
    let out = scratch("splice-two");
    // Pass 2: a slot 45 mm away across the tool axis, beyond the tool's reach of pass 1.
    let jp = two_pass_job(&out, "N80 G0 X-45. Y7.\nN90 G0 Z-2.\nN100 G1 Y-13. F2250.");
    let (spliced, log, full) = change_in_first_pass(&jp, &out, false);
    let pass2 = full.samples.iter().rposition(|r| r.in_cut).unwrap();
    println!(
        "joined at {:?} mm (pass 2 cuts until {:.1} mm); accumulated {} / {} mm², cord {} / {} µm",
        log.joined_at_mm,
        full.samples[pass2].s * 1e3,
        spliced.metrics.accumulated_error_mm2,
        full.metrics.accumulated_error_mm2,
        spliced.metrics.cord_error_um,
        full.metrics.cord_error_um
    );
    let joined = log.joined_at_mm.expect("rejoined in the air move") * 1e-3;
    let first_cut_of_pass2 = full
        .samples
        .iter()
        .enumerate()
        .filter(|(_, r)| r.in_cut && r.s > 30e-3)
        .map(|(i, _)| i)
        .next()
        .unwrap();
    assert!(
        joined < full.samples[first_cut_of_pass2].s,
        "spliced before pass 2"
    );
    let worst = largest_difference(&spliced.samples, &full.samples);
    println!("largest error difference {worst:.3e} m");
    assert!(worst <= 2.0 * REJOIN_TOLERANCE, "{worst:e} m");
    assert_eq!(spliced.metrics.cycle_time_s, full.metrics.cycle_time_s);
    assert!(
        (spliced.metrics.cord_error_um - full.metrics.cord_error_um).abs()
            <= 2.0 * REJOIN_TOLERANCE * 1e6
    );
    let rel = (spliced.metrics.accumulated_error_mm2 - full.metrics.accumulated_error_mm2).abs()
        / full.metrics.accumulated_error_mm2;
    assert!(rel < 1e-2, "accumulated error {rel:e} relative");
}

#[test]
fn a_later_pass_through_the_changed_part_prevents_the_splice() {
    let out = scratch("splice-again");
    // Pass 2: 2 mm below pass 1, along the same line: it cuts the floor pass 1 left.
    let jp = two_pass_job(&out, "N80 G0 X0. Y7.\nN90 G0 Z-4.\nN100 G1 Y-13. F2250.");
    let (spliced, log, full) = change_in_first_pass(&jp, &out, false);
    assert_eq!(
        log.joined_at_mm, None,
        "no splice before a pass through the changed part"
    );
    assert!(spliced.samples == full.samples);
    assert_eq!(spliced.metrics, full.metrics);
}

#[test]
fn a_time_shifted_run_is_not_spliced_before_a_later_cut() {
    let out = scratch("splice-shift");
    // Pass 2 out of reach, but the feedrate level shifts it in time: its teeth would meet the stock at other
    // angles than the reference's.
    let jp = two_pass_job(&out, "N80 G0 X-45. Y7.\nN90 G0 Z-2.\nN100 G1 Y-13. F2250.");
    let (spliced, log, full) = change_in_first_pass(&jp, &out, true);
    assert_eq!(log.joined_at_mm, None);
    assert!(spliced.samples == full.samples);
    assert_eq!(spliced.metrics, full.metrics);
}
