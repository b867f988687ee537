//! Compensation by model-based ILC (`optimiser-proc/src/ilc.rs`) against the paper's mirroring, in-process
//! (flexible robot, analytic cutter) on the paper's case:
//! - on the 0.3× softer robot (`robot-proc/models/tx200-soft.toml`, first modes ≈ 6.6 / 7.7 Hz) mirroring's
//!   first iteration multiplies the accumulated error and the stage keeps the initial path, while the ILC
//!   removes ≥ 80 % of it, every accepted iteration no worse than the last, within the default iteration cap;
//! - on the shipped model the ILC is at least as good as mirroring.

use cosim_tests::*;

/// The paper's case with `method` (and `extra` lines) written into its `[compensation]` section, the default
/// iteration cap.
fn paper_case_with(
    method: &str,
    extra: &str,
    tag: &str,
) -> (std::path::PathBuf, std::path::PathBuf) {
    let out = scratch(tag);
    let text = std::fs::read_to_string(job("optimiser-proc/jobs/paper-case.toml")).unwrap();
    assert!(
        !text.contains("[compensation]"),
        "the paper case has no [compensation] section"
    );
    let jp = out.join("paper-case.toml");
    std::fs::write(
        &jp,
        format!("{text}\n[compensation]\nmethod = \"{method}\"\n{extra}"),
    )
    .unwrap();
    (jp, out)
}

fn stage_errors(robot: &str, method: &str, tag: &str) -> (f64, f64, Vec<f64>) {
    stage_errors_with(robot, method, "", tag)
}

fn stage_errors_with(robot: &str, method: &str, extra: &str, tag: &str) -> (f64, f64, Vec<f64>) {
    let (jp, out) = paper_case_with(method, extra, tag);
    let s = run_inproc_stages(&jp, &out, robot, "analytic", 6).unwrap();
    let initial = s.stages["initial"].accumulated_error_mm2;
    let comp = s.stages["compensated"].accumulated_error_mm2;
    let runs: Vec<f64> = s.runs.iter().map(|r| r.accumulated_error_mm2).collect();
    eprintln!(
        "{robot} / {method}: initial {initial:.5} mm², compensated {comp:.5} mm², runs {runs:?}"
    );
    (initial, comp, runs)
}

#[test]
fn ilc_converges_on_a_softer_robot_where_mirroring_diverges() {
    let soft = "flexible:robot-proc/models/tx200-soft.toml";
    let (a0, mirror, runs) = stage_errors(soft, "mirror", "ilc-soft-mirror");
    assert!(
        runs[1] > 1.5 * a0,
        "mirroring's first iteration diverges: {runs:?}"
    );
    assert_eq!(mirror, a0, "the stage keeps the initial path");
    let (b0, ilc, runs) = stage_errors(soft, "ilc", "ilc-soft-ilc");
    assert_eq!(a0, b0);
    assert!(
        ilc <= 0.2 * b0,
        "ILC removes ≥ 80 %: {b0} → {ilc} ({runs:?})"
    );
    // The accepted iterates (each a new best) decrease; the co-simulations stay within twice the cap.
    let mut best = runs[0];
    let mut accepted = vec![best];
    for &r in &runs[1..] {
        if r < best {
            best = r;
            accepted.push(r);
        }
    }
    assert!(accepted.len() >= 3, "{accepted:?}");
    assert_eq!(best, ilc);
    assert!(runs.len() <= 1 + 2 * 6, "{} co-simulations", runs.len());
}

#[test]
fn ilc_is_at_least_as_good_as_mirroring_on_the_shipped_robot() {
    let (a0, mirror, _) = stage_errors("flexible", "mirror", "ilc-ship-mirror");
    let (b0, ilc, halving) = stage_errors("flexible", "ilc", "ilc-ship-ilc");
    assert_eq!(a0, b0);
    assert!(
        mirror < 0.2 * a0,
        "mirroring works on the shipped robot: {a0} → {mirror}"
    );
    assert!(
        ilc <= mirror * (1.0 + 1e-9),
        "ILC {ilc} vs mirroring {mirror}"
    );
    // The secant line search (`compensation.line_search = "secant"`, `optimiser_proc::line_search`): where the
    // halving search rejects α = 1, ½ and ¼ and ends the stage, the secant of the rejected α = 1 places a
    // shorter step that is accepted (here with the analytic cutter; with the dexel cutter the ILC then goes
    // on to a 13× lower error, BENCHMARKS.md).
    let (c0, secant, runs) = stage_errors_with(
        "flexible",
        "ilc",
        "line_search = \"secant\"\n",
        "ilc-ship-secant",
    );
    assert_eq!(b0, c0);
    let rejected = halving[2..].iter().filter(|a| **a >= halving[1]).count();
    assert_eq!(
        rejected, 3,
        "halving: α = 1, ½, ¼ all rejected: {halving:?}"
    );
    assert_eq!(
        halving[..3],
        runs[..3],
        "the same mirroring step and α = 1 trial"
    );
    assert!(
        secant < ilc,
        "the secant search goes further: {secant} vs {ilc} ({runs:?})"
    );
    // Its steps come from the trials up to their stops: the same with every run whole (`--full-runs`).
    let (jp, out) = paper_case_with("ilc", "line_search = \"secant\"\n", "ilc-ship-secant-full");
    let full = run_inproc_with(&jp, &out, "flexible", "analytic", None, |p| {
        p.checkpoints = false;
    })
    .unwrap();
    let full: Vec<f64> = full.runs.iter().map(|r| r.accumulated_error_mm2).collect();
    assert_eq!(full, runs, "--full-runs gives the same trials");
}
