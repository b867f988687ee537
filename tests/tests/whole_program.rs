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

#[allow(dead_code)]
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
    let recs = &sim.records;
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
        let steady: Vec<_> = recs
            .iter()
            .filter(|r| r.s > run.s_start && r.s < run.s_end)
            .filter(|r| (0.010..=0.030).contains(&prog(r).x))
            .collect();
        assert!(
            steady.len() > 4000,
            "stepdown {k}: {} samples",
            steady.len()
        );
        let mean = steady.iter().map(|r| r.force).sum::<Vector3<f64>>() / steady.len() as f64;
        println!(
            "stepdown {}: mean force {:.1?} N over {} steps; closed form at ap = 1 mm {:.1?}, at 2 mm {:.1?}",
            k + 1,
            mean.as_slice(),
            steady.len(),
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
