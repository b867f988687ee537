//! The second bundled case, `optimiser-proc/jobs/fast-feed-soft-robot.toml` (the paper's shoulder pass at
//! 0.2 mm/tooth, 75 mm/s) on the soft robot model (`robot-proc/models/tx200-soft.toml`), in-process with the
//! analytic cutter: the three stages run, the compensation leaves troubled areas (the transients of the tool
//! entry and exit), and the feedrate stage improves on the compensated stage on the accumulated error (Eq. 7)
//! and the cord error (Eq. 6). Its gain has two parts, both pinned: the re-compensation of the areas
//! (`feedrate.at_nominal_feed`: the evaluation with every level at 75 mm/s) and the level set itself, which must
//! stay clearly below that evaluation (on this engine 0.996 → 0.585 mm²; with the dexel engine of the README's
//! run the levels' share is smaller, README "A softer robot at a productive feed").

use cosim_tests::*;
use optimiser_proc::workflow::optimised::FeedrateParams;

#[test]
fn feedrate_stage_improves_on_the_compensated_soft_robot_at_a_productive_feed() {
    let out = scratch("feed-soft");
    let s = run_inproc_all(
        &job("optimiser-proc/jobs/fast-feed-soft-robot.toml"),
        &out,
        "flexible:robot-proc/models/tx200-soft.toml",
        "analytic",
        6,
        Some(FeedrateParams::default()),
    )
    .unwrap();
    let (i, c, o) = (
        &s.stages["initial"],
        &s.stages["compensated"],
        &s.stages["optimised"],
    );
    let f = s.feedrate.as_ref().expect("feedrate report");
    eprintln!(
        "initial {:.4} mm² / {:.1} µm, compensated {:.4} / {:.1}, optimised {:.4} / {:.1}, at nominal feed {:?}, \
         sections {:?}, levels {:?} mm/s, cycle {:.3} → {:.3} s",
        i.accumulated_error_mm2,
        i.cord_error_um,
        c.accumulated_error_mm2,
        c.cord_error_um,
        o.accumulated_error_mm2,
        o.cord_error_um,
        f.at_nominal_feed,
        f.sections,
        f.levels_mm_s,
        c.cycle_time_s,
        o.cycle_time_s
    );
    // The compensation removes most of the error but leaves troubled areas (entry and exit transients).
    assert!(c.accumulated_error_mm2 < 0.1 * i.accumulated_error_mm2);
    assert!(
        f.sections.len() >= 2,
        "troubled areas after compensation: {:?}",
        f.sections
    );
    assert_eq!(s.statuses["optimised"].status, "improved");
    // The feedrate stage improves on the compensated stage ...
    assert!(
        o.accumulated_error_mm2 < 0.7 * c.accumulated_error_mm2,
        "accumulated {} vs compensated {}",
        o.accumulated_error_mm2,
        c.accumulated_error_mm2
    );
    assert!(
        o.cord_error_um < 0.9 * c.cord_error_um,
        "cord {} vs compensated {}",
        o.cord_error_um,
        c.cord_error_um
    );
    // ... and the levels do, beyond the re-compensation at the nominal feed.
    let (a_nom, _) = f
        .at_nominal_feed
        .expect("the nominal levels were evaluated");
    assert!(
        o.accumulated_error_mm2 < 0.9 * a_nom,
        "optimised {} vs the re-compensation at the nominal feed {a_nom}",
        o.accumulated_error_mm2
    );
    // Every level inside the bounds [0.5, 1.5]·75 mm/s.
    for &l in &f.levels_mm_s {
        assert!((37.5 - 1e-9..=112.5 + 1e-9).contains(&l), "level {l} mm/s");
    }
}

/// Study (run with `--ignored --nocapture`, ≈ 5 min): is a LOWER feed in a troubled area better? On the job
/// as bundled, half or 1.5 times the feed in an area is infeasible (a jerk-limited blend 75 → 37.5 mm/s takes
/// ≈ 7 mm, and the 10 mm of air meet the pass's start and stop ramps); this variant has 25 mm of air on each side.
/// One area at a time: bounds [0.5, 1] then [1, 1.5], the initial simplex step the whole range, so the
/// evaluations after the nominal one each move one area to a bound. Prints every evaluation.
#[test]
#[ignore]
fn one_area_at_a_time_study() {
    let text =
        std::fs::read_to_string(job("optimiser-proc/jobs/fast-feed-soft-robot.toml")).unwrap();
    let text = text
        .replace(
            "start_mm = [1442.44, 0.0, 304.07]",
            "start_mm = [1427.44, 0.0, 304.07]",
        )
        .replace(
            "end_mm = [1532.44, 0.0, 304.07]",
            "end_mm = [1547.44, 0.0, 304.07]",
        );
    assert!(text.contains("1427.44") && text.contains("1547.44"));
    let jp = scratch("feed-soft-long").join("long-air.toml");
    std::fs::write(&jp, text).unwrap();
    for (tag, bounds) in [("slow", [0.5, 1.0]), ("fast", [1.0, 1.5])] {
        let out = scratch(&format!("feed-soft-{tag}"));
        let mut fp = FeedrateParams {
            bounds,
            ..Default::default()
        };
        fp.nelder_mead.initial_step = 1.0;
        fp.nelder_mead.max_evaluations = 4;
        let s = run_inproc_all(
            &jp,
            &out,
            "flexible:robot-proc/models/tx200-soft.toml",
            "analytic",
            6,
            Some(fp),
        )
        .unwrap();
        let f = s.feedrate.as_ref().unwrap();
        eprintln!(
            "{tag}: compensated {:.4} mm², sections {:?}",
            s.stages["compensated"].accumulated_error_mm2, f.sections
        );
        for e in &f.evaluations {
            eprintln!(
                "  levels {:?} mm/s: accumulated {:?} mm², cord {:.1} µm",
                e.0, e.1, e.2
            );
        }
    }
}
