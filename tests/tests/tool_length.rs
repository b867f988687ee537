//! Tool length offsets (`[[tools]] length_offset_mm`, `robot-proc/src/tool_length.rs`): the robot's TCP is
//! the tip of the tool in the spindle. `tests/jobs/two-tools.toml` with its T2 (the D6 slot) 100 mm longer than
//! the reference tool: the tip still follows the program (a TCP left at the reference tool would put it 100 mm
//! off, a wrong sign 200 mm), the slot is cut where the tip is (the D6's removed volume), and the longer lever
//! of the milling force about the robot's wrist deflects the tip more than the reference tool does.

use cosim_tests::*;

/// Mean and largest ‖e‖ (m) over the in-cut steps of the slot (T2's pass), and its removed volume (mm³).
fn slot_figures(length_mm: f64, tag: &str) -> (f64, f64, f64) {
    let out = scratch(tag);
    let dir = job("tests/jobs");
    let text = std::fs::read_to_string(dir.join("two-tools.toml")).unwrap();
    let anchor = "flute_length_mm = 15.0";
    assert!(text.contains(anchor));
    let text = text
        .replace(
            "program = \"two-tools.nc\"",
            &format!(
                "program = {:?}",
                dir.join("two-tools.nc").display().to_string()
            ),
        )
        .replace(
            anchor,
            &format!("{anchor}\nlength_offset_mm = {length_mm:?}"),
        );
    let jp = out.join("two-tools.toml");
    std::fs::write(&jp, text).unwrap();
    let mut set = InprocSet::start(&jp, "flexible", "dexel").unwrap();
    let params = optimiser_proc::workflow::WorkflowParams::from_job(&set.job);
    let traj = set.trajectory.clone();
    let sim = {
        let mut wf = set.workflow(&out, params);
        wf.initial(&traj).unwrap()
    };
    set.finish().unwrap();
    let slot = traj.path.feed_runs()[1];
    let all = sim.records().unwrap();
    let recs: Vec<_> = all
        .iter()
        .filter(|r| r.s > slot.s_start && r.s <= slot.s_end)
        .collect();
    let cut: Vec<f64> = recs
        .iter()
        .filter(|r| r.in_cut)
        .map(|r| r.error().norm())
        .collect();
    let mean = cut.iter().sum::<f64>() / cut.len() as f64;
    let max = cut.iter().copied().fold(0.0, f64::max);
    let removed = recs.iter().map(|r| r.removed_volume).sum::<f64>() * 1e9;
    println!(
        "T2 {length_mm} mm longer: slot error mean {:.1} µm, max {:.1} µm, removed {removed:.1} mm³",
        mean * 1e6,
        max * 1e6
    );
    (mean, max, removed)
}

#[test]
fn a_longer_tool_moves_the_tcp_to_its_tip() {
    let (mean0, _, _) = slot_figures(0.0, "tl-0");
    let (mean, max, removed) = slot_figures(100.0, "tl-100");
    assert!(max < 1e-3, "the tip follows the program: max error {max} m");
    let ideal = 6.0 * 1.0 * 40.0 + 0.5 * std::f64::consts::PI * 9.0;
    assert!(
        removed > 0.95 * ideal && removed < 1.25 * ideal,
        "{removed} mm³ vs {ideal}"
    );
    assert!(
        mean > mean0,
        "longer lever, larger deflection: {mean} vs {mean0}"
    );
}
