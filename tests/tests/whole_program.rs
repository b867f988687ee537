//! A whole CAM program as one co-simulation (flexible robot, dexel cutter, in-process transport): the shipped
//! Fusion-style program `wall-and-pocket-fusion.nc` (header with G28 / G43 H1 / M8, a wall in two stepdowns of
//! 1 mm joined by rapids, a slot entered by a ramp). Checks, on the initial run:
//! - the dexel stock carries over from pass to pass: each stepdown's mean milling force in its steady part
//!   matches the Altintas closed form (down-milling, half immersion) at ap = 1 mm — the layer the first
//!   stepdown left for the second — and is far from the closed form at 2 mm (what the second stepdown would cut
//!   on a fresh block);
//! - the rapids are simulated: along the traverses above the stock the robot moves (its TCP follows the
//!   commanded rapid over tens of mm) and the force is exactly zero;
//! - the metrics exclude them: every cutting section lies inside one pass of feed moves (no rapid inside its
//!   stations), the whole-program cord error is the largest of the sections' and the accumulated error their
//!   sum.

#[path = "../../cutter-proc/tests/common/mod.rs"]
mod oracle;

use std::f64::consts::PI;

use cosim_tests::*;
use nalgebra::Vector3;

/// Program frame origin in the world (m): the job's `path.program_origin_mm`.
const ORIGIN: [f64; 3] = [1.45744, 0.0, 0.30607];

#[test]
fn stepdowns_cut_the_layer_left_and_rapids_are_simulated_but_not_measured() {
    let out = scratch("whole-program");
    let mut set = InprocSet::start(
        &job("optimiser-proc/jobs/wall-and-pocket-fusion.toml"),
        "flexible",
        "dexel",
    )
    .unwrap();
    let params = optimiser_proc::workflow::WorkflowParams::from_job(&set.job);
    let traj = set.trajectory.clone();
    let job = set.job.clone();
    let (sim, summary) = {
        let mut wf = set.workflow(&out, params);
        let sim = wf.initial(&traj).unwrap();
        (sim, wf.summary.clone())
    };
    set.finish().unwrap();
    let path = &traj.path;
    let runs = path.feed_runs();
    assert_eq!(runs.len(), 3, "two stepdowns and the slot");
    let recs = &sim.records().unwrap();
    let prog = |r: &optimiser_proc::record::StepRecord| r.nominal - Vector3::from(ORIGIN);

    // Stock carried over: steady part of each stepdown (program X 10 … 30, at depth).
    let c = &job.cutting;
    let coefficients = cutter_proc::CuttingCoefficients {
        ktc: c.shear_coefficients_mpa[0] * 1e6,
        krc: c.shear_coefficients_mpa[1] * 1e6,
        kac: c.shear_coefficients_mpa[2] * 1e6,
        kte: c.edge_coefficients_n_per_mm[0] * 1e3,
        kre: c.edge_coefficients_n_per_mm[1] * 1e3,
        kae: c.edge_coefficients_n_per_mm[2] * 1e3,
        edge_length: job.edge_force_length(),
    };
    let closed = |ap: f64| {
        oracle::closed_form_mean(
            &coefficients,
            PI / 2.0,
            PI,
            ap,
            2.0 * c.feed_per_tooth_mm * 1e-3,
            2,
            0.5 * job.tool.diameter_mm * 1e-3,
            job.tool.helix_deg.to_radians(),
        )
        .0
    };
    let (f1, f2) = (closed(1e-3), closed(2e-3));
    for (k, run) in runs[..2].iter().enumerate() {
        let (mean, n) = steady_mean(recs, run);
        assert!(n > 4000, "stepdown {k}: {n} samples");
        println!(
            "stepdown {}: mean force {:.1?} N over {n} steps; closed form at ap = 1 mm {:.1?}, at 2 mm {:.1?}",
            k + 1,
            mean.as_slice(),
            f1.as_slice(),
            f2.as_slice()
        );
        // The flexible robot vibrates and deflects (tens of µm on a 1 mm depth): 12 % of |F̄| per component.
        for i in 0..3 {
            assert!(
                (mean[i] - f1[i]).abs() < 0.12 * f1.norm(),
                "stepdown {}: component {i}: {mean:?} vs the closed form at 1 mm {f1:?}",
                k + 1
            );
        }
        assert!(
            (mean - f2).norm() > 0.35 * f2.norm(),
            "stepdown {}: {mean:?} is the force of a 2 mm cut {f2:?}",
            k + 1
        );
    }

    // Rapids simulated: the traverses above the stock (program z ≥ 4 mm) have no force, and the robot moves.
    let air: Vec<_> = recs
        .iter()
        .filter(|r| path.is_rapid_at(r.s) && prog(r).z >= 4e-3)
        .collect();
    assert!(air.len() > 1000, "{} rapid samples in the air", air.len());
    assert!(air.iter().all(|r| r.force == Vector3::zeros() && !r.in_cut));
    let (lo, hi) = air
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| {
            (lo.min(r.actual.x), hi.max(r.actual.x))
        });
    assert!(
        hi - lo > 0.045,
        "the robot's TCP moves along the traverses: {:.1} mm in x",
        (hi - lo) * 1e3
    );
    for r in &air {
        assert!(
            (r.actual - r.commanded).norm() < 1e-3,
            "the robot follows the rapid within 1 mm at s = {}",
            r.s
        );
    }

    // Metrics exclude the rapids: each section inside one pass, its stations on feed moves only.
    let m = &summary.stages["initial"];
    assert_eq!(m.sections.len(), 3, "{:?}", m.sections);
    for (sec, run) in m.sections.iter().zip(&runs) {
        let (a, b) = (sec.s_mm[0] * 1e-3, sec.s_mm[1] * 1e-3);
        assert!(
            a >= run.s_start - 1e-12 && b <= run.s_end + 1e-12,
            "{sec:?} outside {run:?}"
        );
        for k in 0..=200 {
            assert!(!path.is_rapid_at(a + (b - a) * k as f64 / 200.0));
        }
    }
    let cord = m
        .sections
        .iter()
        .map(|s| s.cord_error_um)
        .fold(0.0, f64::max);
    let acc: f64 = m.sections.iter().map(|s| s.accumulated_error_mm2).sum();
    let stations: usize = m.sections.iter().map(|s| s.stations).sum();
    assert_eq!(m.cord_error_um, cord);
    assert!((m.accumulated_error_mm2 - acc).abs() < 1e-9 * acc);
    assert_eq!(m.stations, stations);
    // The program lines of the passes: the plunge N65 (line 17) … the pass N70 (line 18), etc.
    let lines: Vec<[usize; 2]> = m.sections.iter().map(|s| s.lines).collect();
    assert_eq!(lines, [[17, 18], [22, 23], [29, 31]]);
    assert_eq!(summary.statuses["initial"].status, "done");
}

/// Mean force (N) of the records on the feed run `run` whose program x lies in [10, 30] mm (steady cut).
fn steady_mean(
    recs: &[optimiser_proc::record::StepRecord],
    run: &trajectory::FeedRun,
) -> (Vector3<f64>, usize) {
    let steady: Vec<_> = recs
        .iter()
        .filter(|r| r.s > run.s_start && r.s < run.s_end)
        .filter(|r| (0.010..=0.030).contains(&(r.nominal.x - ORIGIN[0])))
        .collect();
    let n = steady.len();
    (
        steady.iter().map(|r| r.force).sum::<Vector3<f64>>() / n.max(1) as f64,
        n,
    )
}

#[test]
fn a_tool_change_cuts_with_the_new_tool_at_its_spindle_speed() {
    let out = scratch("two-tools");
    let mut set = InprocSet::start(&job("tests/jobs/two-tools.toml"), "flexible", "dexel").unwrap();
    let params = optimiser_proc::workflow::WorkflowParams::from_job(&set.job);
    let traj = set.trajectory.clone();
    let job = set.job.clone();
    let sim = {
        let mut wf = set.workflow(&out, params);
        wf.initial(&traj).unwrap()
    };
    set.finish().unwrap();
    assert_eq!(job.program_tools(), [1, 2]);
    let runs = traj.path.feed_runs();
    assert_eq!(runs.len(), 2);
    // The plan commands T1 at 11250 rpm on the wall, T2 at 15000 rpm on the slot.
    let rpm = |w: f64| w * 30.0 / PI;
    let plan = sim.plan(job.dt()).unwrap();
    for (run, (tool, speed)) in runs.iter().zip([(1, 11250.0), (2, 15000.0)]) {
        let mid = 0.5 * (run.s_start + run.s_end);
        let sp = plan.setpoints.iter().find(|p| p.s >= mid).unwrap();
        assert_eq!(sp.machine.tool, tool);
        assert!((rpm(sp.machine.spindle_speed) - speed).abs() < 1e-9);
    }
    let c = &job.cutting;
    let k = cutter_proc::CuttingCoefficients::from_mpa_n_per_mm(
        c.shear_coefficients_mpa[0],
        c.shear_coefficients_mpa[1],
        c.shear_coefficients_mpa[2],
        c.edge_coefficients_n_per_mm[0],
        c.edge_coefficients_n_per_mm[1],
        c.edge_coefficients_n_per_mm[2],
    );
    // T1: D10 half immersion (down-milling), f_z = 0.1 mm; T2: D6 full slot, f_z = 30 mm/s / (2 · 250 Hz).
    let expect = [
        oracle::closed_form_mean(&k, PI / 2.0, PI, 1e-3, 2e-4, 2, 5e-3, 30f64.to_radians()).0,
        oracle::closed_form_mean(&k, 0.0, PI, 1e-3, 1.2e-4, 2, 3e-3, 30f64.to_radians()).0,
    ];
    for (k, (run, f)) in runs.iter().zip(&expect).enumerate() {
        let (mean, n) = steady_mean(&sim.records().unwrap(), run);
        println!(
            "pass {} (T{}): mean force {:.1?} N over {n} steps, closed form {:.1?}",
            k + 1,
            k + 1,
            mean.as_slice(),
            f.as_slice()
        );
        assert!(n > 4000, "{n}");
        for i in 0..3 {
            assert!(
                (mean[i] - f[i]).abs() < 0.12 * f.norm(),
                "pass {}: {mean:?} vs {f:?}",
                k + 1
            );
        }
    }
    // T2's slot: the removed volume is that of a 6 mm slot 1 mm deep over the 40 mm in the block plus the
    // half-disc at its end (a D10 would remove 439 mm³), and the force repeats at T2's tooth period
    // (2 flutes at 15000 rpm: 2 ms = 20 steps; at T1's 11250 rpm it would be 26.7 steps).
    let slot = &runs[1];
    let removed: f64 = sim
        .records()
        .unwrap()
        .iter()
        .filter(|r| r.s > slot.s_start && r.s <= slot.s_end)
        .map(|r| r.removed_volume)
        .sum::<f64>()
        * 1e9;
    let ideal = 6.0 * 1.0 * 40.0 + 0.5 * PI * 9.0;
    println!("slot removed {removed:.1} mm³ (ideal {ideal:.1} mm³)");
    // The flexible robot deflects into the cut (its z error is ~0.1 mm on a 1 mm depth): up to +25 %.
    assert!(
        removed > 0.95 * ideal && removed < 1.25 * ideal,
        "{removed} mm³ vs {ideal}"
    );
    let f: Vec<f64> = sim
        .records()
        .unwrap()
        .iter()
        .filter(|r| r.s > slot.s_start && r.s < slot.s_end)
        .filter(|r| (0.010..=0.030).contains(&(r.nominal.x - ORIGIN[0])))
        .map(|r| r.force.norm())
        .collect();
    let m = f.iter().sum::<f64>() / f.len() as f64;
    let corr = |lag: usize| -> f64 {
        (0..f.len() - lag)
            .map(|i| (f[i] - m) * (f[i + lag] - m))
            .sum::<f64>()
    };
    let best = (12..36)
        .max_by(|a, b| corr(*a).total_cmp(&corr(*b)))
        .unwrap();
    println!("slot force period: {best} steps");
    assert!((19..=21).contains(&best), "tooth period {best} steps");
}

#[test]
fn feed_moves_without_a_clockwise_spindle_are_refused_by_the_cutter_at_their_line() {
    let text = std::fs::read_to_string(job("tests/jobs/two-tools.toml")).unwrap();
    let program = std::fs::read_to_string(job("tests/jobs/two-tools.nc")).unwrap();
    for (tag, from, to, bad) in [
        // M4 for the slot: the first feed move after it (N125, the plunge).
        (
            "m4",
            "N105 S15000 M3",
            "N105 S15000 M4",
            "N125 G1 Z-1. F300.",
        ),
        // The spindle stopped (M5 moved before the slot's plunge).
        ("m5", "N120 G0 Z1.", "N120 G0 Z1. M5", "N125 G1 Z-1. F300."),
    ] {
        let dir = scratch(&format!("spindle-{tag}"));
        std::fs::create_dir_all(&dir).unwrap();
        let nc = program.replace(from, to);
        assert_ne!(nc, program);
        std::fs::write(dir.join("two-tools.nc"), &nc).unwrap();
        std::fs::write(dir.join("job.toml"), &text).unwrap();
        let (job, src) = job::Job::load(&dir.join("job.toml")).unwrap();
        let e = cutter_proc::checks::check_job(&job, &src)
            .unwrap_err()
            .to_string();
        let at = nc.lines().position(|l| l.starts_with(bad)).unwrap() + 1;
        assert!(
            e.contains(&format!("two-tools.nc:{at}: feed move")),
            "{tag}: {e}"
        );
    }
}
