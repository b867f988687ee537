//! Pins the feedrate stage (issue 7) where the earlier tests do not reach: the window-size study and the
//! optimised path through `optimiser-proc run` (real processes, flexible robot, analytic cutter), the exit code 2
//! and message of every bad feedrate flag, the cycle-time weight of the objective f = e_acc·(1 + w·(T/T_c − 1))
//! against the accumulated errors of the run log and cycle times rebuilt from the trajectory (and a closed-form
//! LSPB), and the chosen levels in the commanded feed of the optimised run.
//!
//! The case: `tests/jobs/short.toml` with `[compensation] threshold_um = 10` (its compensated error stays below
//! 50 µm) and 3 mm more air at each end of the pass, so that the troubled section (the whole engagement, 16 mm)
//! lies on the plateau of the base profile: its start/stop ramps take 2.3 mm and on the unmodified job the
//! section would start at 2 mm, inside the start ramp (sections are clipped to the plateau: see the last test).
//! Its robot calibrates gravity at the first setpoint only (`robot.gravity_compensation = "first_setpoint"`):
//! with the default static model at every setpoint the compensated error stays below 10 µm and the stage has
//! nothing to do (`tests/feedrate_stage.rs`). Its compensation is the paper's mirroring (`compensation.method =
//! "mirror"`), as in the paper's workflow that these tests follow.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::Duration;

use cosim_tests::*;
use job::Job;
use optimiser_proc::workflow::optimised::FeedrateParams;
use optimiser_proc::workflow::summary::Summary;
use serde_json::Value;

const LIMIT: Duration = Duration::from_secs(120);
const SHORT: &str = "tests/jobs/short.toml";
/// Nominal feed of the short job f_z·z·N = 0.1 mm · 2 · 11 250/60 (m/s).
const V: f64 = 0.0375;
/// Profile limits of the short job (defaults: `max_acceleration_m_s2` 1, `max_jerk_m_s3` 10).
const A_MAX: f64 = 1.0;
const J_MAX: f64 = 10.0;

/// A scratch copy of the short job with the threshold lowered to `threshold_um` and gravity calibrated at the
/// first setpoint only; `more_air`: the pass 3 mm longer at each end (26 mm instead of 20 mm, the stock
/// unchanged).
fn lowered_job(dir: &Path, threshold_um: f64, more_air: bool) -> PathBuf {
    let text = std::fs::read_to_string(job(SHORT)).unwrap();
    assert!(text.contains("\n[path]\n") && !text.contains("[compensation]"));
    let mut t = text
        .replace(
            "\n[path]\n",
            &format!(
                "\n[compensation]\nmethod = \"mirror\"\nthreshold_um = {threshold_um:?}\n\n[path]\n"
            ),
        )
        .replacen(
            "\n[robot]\n",
            "\n[robot]\ngravity_compensation = \"first_setpoint\"\n",
            1,
        );
    if more_air {
        for (from, to) in [
            ("start_mm = [1450.44,", "start_mm = [1447.44,"),
            ("end_mm = [1470.44,", "end_mm = [1473.44,"),
        ] {
            assert!(t.contains(from), "{from} in the short job");
            t = t.replace(from, to);
        }
    }
    let p = dir.join("lowered.toml");
    std::fs::write(&p, t).unwrap();
    p
}

/// `scripts/cosim.sh` with the flexible robot and the analytic cutter on a fresh prefix, optimiser arguments
/// `extra`; checks that the set leaves no shared memory behind.
fn launch_set(tag: &str, job: &Path, out: &Path, extra: &[&str]) -> Output {
    let robot = format!(
        "{} run --model flexible",
        bin("robot-proc").unwrap().display()
    );
    let cutter = format!(
        "{} run --engine analytic",
        bin("cutter-proc").unwrap().display()
    );
    let p = prefix(tag);
    let mut args = vec![
        "--prefix", &p, "--robot", &robot, "--cutter", &cutter, "--", "--quiet",
    ];
    args.extend_from_slice(extra);
    let o = launch(job, out, &args, LIMIT).unwrap();
    assert!(leftovers(&p).is_empty(), "{:?}", leftovers(&p));
    o
}

fn summary_json(out: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

fn num(v: &Value, ptr: &str) -> f64 {
    v.pointer(ptr)
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("no number at {ptr} in {v}"))
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-300)
}

/// Columns `names` of a CSV file (header checked by name), one Vec per row.
fn csv_columns(path: &Path, names: &[&str]) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let idx: Vec<usize> = names
        .iter()
        .map(|n| {
            header
                .iter()
                .position(|h| h == n)
                .unwrap_or_else(|| panic!("{n} in {header:?}"))
        })
        .collect();
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            idx.iter().map(|&i| f[i].parse::<f64>().unwrap()).collect()
        })
        .collect()
}

// ───────────────────────────── through the binary ─────────────────────────────

#[test]
fn window_study_through_the_binary() {
    let out = scratch("fcli-ws");
    // At 40 µm the section depends on the window (at 10 µm it is the whole engagement at every window). The best
    // window is given second, so taking the first row would fail.
    let jp = lowered_job(&out, 40.0, true);
    let o = launch_set(
        "fws",
        &jp,
        &out,
        &["--windows-ms", "100,50", "--max-evaluations", "3"],
    );
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));

    // window_study.csv: one row per window, in the given order.
    let csv = std::fs::read_to_string(out.join("window_study.csv")).unwrap();
    assert_eq!(
        csv.lines().next(),
        Some("window_ms,sections,cord_error_um,accumulated_error_mm2,share_below_threshold,cycle_time_s")
    );
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 2, "{csv}");
    assert_eq!((rows[0][0], rows[1][0]), (100.0, 50.0));
    for r in &rows {
        assert!(r[1] >= 1.0, "a troubled section at each window: {csv}");
        assert!(r[2] > 0.0 && r[3] > 0.0 && (0.0..=1.0).contains(&r[4]) && r[5] > 0.5);
    }

    // The terminal table: a header with "window (ms)", then one row per window with the CSV's numbers.
    let stdout = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = stdout.lines().collect();
    let h = lines
        .iter()
        .position(|l| l.contains("window (ms)"))
        .unwrap_or_else(|| panic!("window table header: {stdout}"));
    for (k, r) in rows.iter().enumerate() {
        let cells: Vec<&str> = lines[h + 1 + k].split_whitespace().collect();
        let want = [
            format!("{}", r[0]),
            format!("{}", r[1]),
            format!("{:.1}", r[2]),
            format!("{:.5}", r[3]),
            format!("{:.1}", r[4] * 100.0),
            format!("{:.3}", r[5]),
        ];
        assert_eq!(cells, want, "table row {k}: {stdout}");
    }

    // summary.json: the same rows, and the best window (lowest accumulated error) is the optimised stage.
    let s = summary_json(&out);
    let ws = s["window_study"].as_array().expect("window_study rows");
    assert_eq!(ws.len(), 2);
    let keys = [
        "window_ms",
        "sections",
        "cord_error_um",
        "accumulated_error_mm2",
        "share_below_threshold",
        "cycle_time_s",
    ];
    for (j, r) in ws.iter().zip(&rows) {
        for (k, key) in keys.iter().enumerate() {
            let x = num(j, &format!("/{key}"));
            assert!(close(x, r[k], 1e-12), "{key}: json {x} vs csv {}", r[k]);
        }
    }
    let best = if rows[1][3] < rows[0][3] { 1 } else { 0 };
    assert!(
        !close(rows[0][3], rows[1][3], 1e-6) && best == 1,
        "the windows give different results, the second the best: {rows:?}"
    );
    let opt = &s["stages"]["optimised"];
    for (k, key) in keys.iter().enumerate().skip(2) {
        let x = num(opt, &format!("/{key}"));
        assert!(
            close(x, rows[best][k], 1e-12),
            "stages.optimised.{key} = {x}, best window's {}",
            rows[best][k]
        );
    }
    // The feedrate report is the best window's: its best objective (w = 0: the accumulated error) is that row's.
    let sections = s["feedrate"]["sections"].as_array().unwrap().len();
    assert_eq!(sections as f64, rows[best][1]);
    let best_f = s["feedrate"]["evaluations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e[1].as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(close(best_f, rows[best][3], 1e-12), "{best_f} vs {rows:?}");
    // At most 3 evaluations of at most 1 + 2 co-simulations per window.
    let optimised_runs = s["runs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["stage"] == "optimised")
        .count();
    assert!(
        (2..=2 * 3 * 3).contains(&optimised_runs),
        "{optimised_runs}"
    );
    println!("window study: {rows:?}");
}

#[test]
fn optimised_path_end_to_end_through_the_binary() {
    let out = scratch("fcli-opt");
    let jp = lowered_job(&out, 10.0, true);
    let o = launch_set("fopt", &jp, &out, &["--max-evaluations", "2"]);
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.lines().any(|l| l.starts_with("optimised")),
        "{stdout}"
    );
    assert!(!stdout.contains("window (ms)"), "no study with one window");
    let s = summary_json(&out);
    let (comp, opt) = (&s["stages"]["compensated"], &s["stages"]["optimised"]);
    let (ac, ao) = (
        num(comp, "/accumulated_error_mm2"),
        num(opt, "/accumulated_error_mm2"),
    );
    // The optimised stage's gains: Table 2's four numbers, acc vs compensated = 1 − e_opt/e_comp.
    let g = &opt["gains"];
    for k in [
        "cord_vs_initial",
        "cord_vs_compensated",
        "acc_vs_initial",
        "acc_vs_compensated",
    ] {
        assert!(g[k].is_f64(), "stages.optimised.gains.{k}: {g}");
    }
    assert!(
        close(num(g, "/acc_vs_compensated"), 1.0 - ao / ac, 1e-9),
        "{g}"
    );
    assert!(
        ao <= ac * (1.0 + 1e-12),
        "never worse than compensated: {ao} vs {ac}"
    );

    let f = &s["feedrate"];
    let evals = f["evaluations"].as_array().unwrap();
    assert!((1..=2).contains(&evals.len()), "{f}");
    // at_nominal_feed: the re-compensation at the nominal level — a real co-simulated accumulated error (one of
    // the logged runs, no worse than the compensated stage, which it starts from), and its cord error.
    let at = f["at_nominal_feed"].as_array().expect("at_nominal_feed");
    let (an, cn) = (at[0].as_f64().unwrap(), at[1].as_f64());
    assert!(
        cn.is_some_and(|c| c > 0.0),
        "cord error at nominal feed: {f}"
    );
    assert!(an <= ac * (1.0 + 1e-12), "{an} vs compensated {ac}");
    let runs = s["runs"].as_array().unwrap();
    assert!(
        runs.iter().any(
            |r| r["stage"] == "optimised" && close(num(r, "/accumulated_error_mm2"), an, 1e-12)
        ),
        "at_nominal_feed {an} is one of the optimised runs: {runs:?}"
    );
    let nc = std::fs::read_to_string(out.join("corrected.nc")).unwrap();
    // The corrected pass as G1 chords of the corrected path (within 1 µm), the feed given where it changes.
    let g1: Vec<&str> = nc.lines().filter(|l| l.starts_with("G1 ")).collect();
    assert!(
        g1.len() >= 10,
        "G1 chords of the corrected pass: {}",
        g1.len()
    );
    assert!(
        g1[0].contains(" F"),
        "the first chord carries the feed: {}",
        g1[0]
    );
    assert!(
        !nc.lines()
            .any(|l| l.starts_with("G1 ") && l.contains(" F0")),
        "{nc}"
    );
    assert!(out.join("run_optimised.csv").exists() && out.join("corrected_setpoints.csv").exists());
    println!("optimised: acc {ao} mm² (compensated {ac}), at nominal feed {an} / {cn:?} µm");
}

/// `optimiser-proc run` alone with one extra flag: it must refuse before it looks for any peer.
fn run_alone(flag: &str) -> Output {
    let p = prefix("fbad");
    let out = scratch("fcli-bad");
    let mut cmd = Command::new(bin("optimiser-proc").unwrap());
    cmd.args(["run", "--quiet", "--startup-s", "2", "--prefix", &p])
        .arg("--job")
        .arg(job(SHORT))
        .arg("--out")
        .arg(&out)
        .arg(flag);
    let o = wait_limit(spawn(&mut cmd).unwrap(), LIMIT).unwrap().0;
    assert!(leftovers(&p).is_empty(), "{flag}: {:?}", leftovers(&p));
    o
}

#[test]
fn bad_feedrate_flags_exit_2_naming_flag_and_value() {
    // (argument, what the message must contain: the flag with the value as main.rs / clap print it)
    let cases = [
        ("--cycle-time-weight=-1", "--cycle-time-weight -1:"),
        ("--cycle-time-weight=NaN", "--cycle-time-weight NaN:"),
        ("--cycle-time-weight=inf", "--cycle-time-weight inf:"),
        ("--feed-bounds=1.2,0.8", "--feed-bounds [1.2, 0.8]:"),
        ("--feed-bounds=0,1.5", "--feed-bounds [0.0, 1.5]:"),
        ("--feed-bounds=-0.5,1.5", "--feed-bounds [-0.5, 1.5]:"),
        ("--feed-bounds=0.8", "--feed-bounds [0.8]:"),
        ("--max-evaluations=0", "--max-evaluations 0:"),
        ("--windows-ms=-50", "--windows-ms [-50.0]:"),
        ("--windows-ms=50,-100", "--windows-ms [50.0, -100.0]:"),
        // An empty list never reaches main.rs: clap refuses the empty number (also exit 2).
        ("--windows-ms=", "invalid value '' for '--windows-ms"),
    ];
    for (arg, needle) in cases {
        let o = run_alone(arg);
        let e = stderr(&o);
        assert_eq!(code(&o), Some(2), "{arg}: {e}");
        assert!(
            e.contains(needle),
            "{arg}: message names flag and value ({needle}): {e}"
        );
    }
}

/// `--feed-bounds 1,1` (lo = hi) leaves the optimiser nothing to search: refused before any co-simulation.
#[test]
fn feed_bounds_with_lo_equal_hi_exit_2() {
    let o = run_alone("--feed-bounds=1,1");
    let e = stderr(&o);
    assert_eq!(code(&o), Some(2), "{e}");
    assert!(e.contains("--feed-bounds"), "{e}");
}

// ───────────────────────────── in process: weight and levels ─────────────────────────────

/// Two in-process runs of the feedrate stage on the same case, with cycle-time weights 0 and [`W`]; the budget
/// (2 evaluations) makes both evaluate the same two levels (the deterministic initial simplex: v_f and 1.1·v_f).
struct WeightRuns {
    job: PathBuf,
    w0: Summary,
    w: Summary,
    out_w: PathBuf,
}

const W: f64 = 10.0;

fn weight_runs() -> &'static WeightRuns {
    static RUNS: OnceLock<WeightRuns> = OnceLock::new();
    RUNS.get_or_init(|| {
        let dir = scratch("fcli-w");
        let jp = lowered_job(&dir, 10.0, true);
        let run = |w: f64, tag: &str| {
            let mut fp = FeedrateParams::default();
            fp.troubled.threshold = 10e-6;
            fp.nelder_mead.max_evaluations = 2;
            fp.recompensation_iterations = 1;
            fp.cycle_time_weight = w;
            let out = dir.join(tag);
            let s = run_inproc_all(&jp, &out, "flexible", "analytic", 2, Some(fp)).unwrap();
            (s, out)
        };
        let (w0, _) = run(0.0, "w0");
        let (w, out_w) = run(W, "w");
        WeightRuns {
            job: jp,
            w0,
            w,
            out_w,
        }
    })
}

/// Evaluations of a feedrate report: (levels mm/s, objective, cord µm or None when infeasible).
fn evaluations(s: &Summary) -> Vec<(Vec<f64>, f64, Option<f64>)> {
    // An infeasible evaluation's cord error is NaN (null in summary.json).
    s.feedrate
        .as_ref()
        .unwrap()
        .evaluations
        .iter()
        .map(|(l, f, c)| {
            // An infeasible level set has no objective value (never the penalty) and no cord error.
            assert_eq!(f.is_none(), !c.is_finite(), "{l:?}: {f:?} {c}");
            (
                l.clone(),
                f.unwrap_or(f64::NAN),
                c.is_finite().then_some(*c),
            )
        })
        .collect()
}

/// Troubled sections of a report, in m.
fn sections_m(s: &Summary) -> Vec<(f64, f64)> {
    s.feedrate
        .as_ref()
        .unwrap()
        .sections
        .iter()
        .map(|&(a, b, _)| (a * 1e-3, b * 1e-3))
        .collect()
}

/// The best accumulated error of each evaluation's co-simulations, from the run log: an evaluation's first run
/// is logged with `iteration` = its index in the log, its re-compensation runs with 1, 2, …
fn best_acc_per_evaluation(s: &Summary) -> Vec<f64> {
    let mut groups: Vec<f64> = Vec::new();
    for (i, r) in s.runs.iter().enumerate() {
        if r.stage != job::Stage::Optimised {
            continue;
        }
        if r.iteration == i {
            groups.push(r.accumulated_error_mm2);
        } else {
            let g = groups
                .last_mut()
                .expect("a re-compensation run follows its evaluation's first run");
            *g = g.min(r.accumulated_error_mm2);
        }
    }
    groups
}

/// Cycle time (s) of the job's trajectory with inside overlays `levels` (m/s) on `sections`, as the workflow
/// counts it: (number of setpoints − 1)·dt.
fn cycle_time(jp: &Path, sections: &[(f64, f64)], levels: &[f64]) -> f64 {
    let (job, _) = Job::load(jp).unwrap();
    let mut traj = job.try_trajectory().unwrap();
    let ov: Vec<trajectory::Overlay> = sections
        .iter()
        .zip(levels)
        .map(|(&(a, b), &l)| trajectory::Overlay::inside(a, b, l))
        .collect();
    traj.set_overlays(&ov).unwrap();
    let plan = optimiser_proc::plan::plan_from(&traj, job.dt()).unwrap();
    (plan.setpoints.len() - 1) as f64 * job.dt()
}

/// Closed-form jerk-limited (S-curve) blend between speeds v0 and v1: (duration s, distance m). Triangular
/// acceleration when |Δv|·J < A² (τ = 2√(|Δv|/J)), else trapezoidal (τ = |Δv|/A + A/J); distance (v0 + v1)/2·τ.
fn blend(v0: f64, v1: f64) -> (f64, f64) {
    let dv = (v1 - v0).abs();
    let tau = if dv * J_MAX < A_MAX * A_MAX {
        2.0 * (dv / J_MAX).sqrt()
    } else {
        dv / A_MAX + A_MAX / J_MAX
    };
    (tau, 0.5 * (v0 + v1) * tau)
}

#[test]
fn cycle_time_weight_enters_the_objective_exactly() {
    let r = weight_runs();
    let dt = 1e-4;
    for (w, s) in [(0.0, &r.w0), (W, &r.w)] {
        let evals = evaluations(s);
        let acc = best_acc_per_evaluation(s);
        let secs = sections_m(s);
        assert_eq!(secs.len(), 1, "one troubled section: {secs:?}");
        let (sa, sb) = secs[0];
        assert!(sa > 4e-3 && sb < 22e-3, "{secs:?}");
        let feasible: Vec<_> = evals.iter().filter(|e| e.2.is_some()).collect();
        assert_eq!(evals.len(), 2, "{evals:?}");
        assert_eq!(
            feasible.len(),
            acc.len(),
            "one co-simulated group per feasible evaluation"
        );
        assert_eq!(feasible.len(), 2, "both levels feasible: {evals:?}");
        let tc = s.stages["compensated"].cycle_time_s;
        assert!(
            close(tc, cycle_time(&r.job, &[], &[]), 1e-15),
            "T_c rebuilt: {tc}"
        );
        let mut largest_effect: f64 = 0.0;
        for ((levels, f, _), a) in feasible.iter().zip(&acc) {
            let lv: Vec<f64> = levels.iter().map(|l| l * 1e-3).collect();
            let t = cycle_time(&r.job, &secs, &lv);
            // Independent oracle of T: the closed-form LSPB (two inside blends, plateau at the level), within
            // the sampling of both cycle times.
            let l = lv[0];
            let ((t_in, d_in), (t_out, d_out)) = (blend(V, l), blend(l, V));
            let len = sb - sa;
            let t_closed = tc - len / V + t_in + t_out + (len - d_in - d_out) / l;
            assert!(
                (t - t_closed).abs() <= 2.0 * dt + 1e-12,
                "T {t} vs closed form {t_closed}"
            );
            let factor = 1.0 + w * (t / tc - 1.0);
            assert!(
                close(*f, a * factor, 1e-12),
                "w = {w}, level {l} m/s: objective {f} vs e_acc {a}·(1 + w·(T/T_c − 1)) = {}",
                a * factor
            );
            largest_effect = largest_effect.max((factor - 1.0).abs());
        }
        if w > 0.0 {
            // Ignoring the weight would miss the objective by this much (≫ the 1e-12 tolerance).
            assert!(largest_effect > 0.1, "weight effect {largest_effect}");
        }
        println!("w = {w}: evaluations {evals:?}, best e_acc per evaluation {acc:?}, T_c {tc} s");
    }
    // Same levels, same co-simulations: the two objectives differ by the cycle-time factor only.
    let (e0, ew) = (evaluations(&r.w0), evaluations(&r.w));
    let secs = sections_m(&r.w);
    let tc = r.w.stages["compensated"].cycle_time_s;
    for (a, b) in e0.iter().zip(&ew) {
        assert_eq!(a.0, b.0, "same levels evaluated");
        let t = cycle_time(&r.job, &secs, &[a.0[0] * 1e-3]);
        assert!(
            close(b.1, a.1 * (1.0 + W * (t / tc - 1.0)), 1e-12),
            "{a:?} {b:?}"
        );
    }
    // The weight moves the choice toward the faster feed: w = 0 keeps the nominal level, w = 10 takes 1.1·v_f,
    // and the optimised cycle time drops accordingly.
    let level = |s: &Summary| s.feedrate.as_ref().unwrap().levels_mm_s[0];
    let (l0, lw) = (level(&r.w0), level(&r.w));
    assert!(close(l0, V * 1e3, 1e-12), "w = 0 keeps v_f: {l0}");
    assert!(
        lw > l0 * 1.05,
        "w = {W} chooses a faster level: {lw} vs {l0}"
    );
    let (t0, tw) = (
        r.w0.stages["optimised"].cycle_time_s,
        r.w.stages["optimised"].cycle_time_s,
    );
    assert!(tw < t0, "cycle time {tw} < {t0}");
    assert!(close(tw, cycle_time(&r.job, &secs, &[lw * 1e-3]), 1e-15));
}

#[test]
fn chosen_levels_are_the_commanded_feed_of_the_optimised_run() {
    let r = weight_runs();
    let f = r.w.feedrate.as_ref().unwrap();
    let levels: Vec<f64> = f.levels_mm_s.iter().map(|x| x * 1e-3).collect();
    let secs = sections_m(&r.w);
    assert_eq!(levels.len(), secs.len());
    assert!(
        levels.iter().any(|l| (l - V).abs() > 1e-3 * V),
        "a level other than the nominal feed was chosen: {levels:?}"
    );
    let rows = csv_columns(&r.out_w.join("run_optimised.csv"), &["s_m", "feed_m_s"]);
    let length = 26e-3;
    let (_, d_ramp) = blend(0.0, V);
    let eps = 1e-8;
    let (mut n_plateau, mut n_nominal) = (vec![0usize; secs.len()], 0usize);
    for row in &rows {
        let (s, feed) = (row[0], row[1]);
        let mut in_section = false;
        for (k, (&(sa, sb), &l)) in secs.iter().zip(&levels).enumerate() {
            let (d_in, d_out) = (blend(V, l).1, blend(l, V).1);
            if s > sa + d_in + eps && s < sb - d_out - eps {
                assert!(
                    close(feed, l, 1e-9),
                    "s = {s} m on plateau {k}: feed {feed} vs level {l}"
                );
                n_plateau[k] += 1;
            }
            in_section |= s >= sa - eps && s <= sb + eps;
        }
        if !in_section && s > d_ramp + eps && s < length - d_ramp - eps {
            assert!(
                close(feed, V, 1e-9),
                "s = {s} m outside the sections: feed {feed} vs {V}"
            );
            n_nominal += 1;
        }
    }
    // Non-vacuous: hundreds of steps on each plateau (≈ 740 steps, 2.8 mm, on the exit area the first-setpoint
    // calibration leaves above 10 µm) and hundreds at the nominal feed around the sections.
    assert!(n_plateau.iter().all(|&n| n > 500), "{n_plateau:?}");
    assert!(n_nominal > 500, "{n_nominal}");
    println!("levels {levels:?} m/s on {secs:?} m: {n_plateau:?} plateau steps, {n_nominal} nominal steps");
}

/// On the unmodified short job (engagement from 2 mm, the start ramp to 2.3 mm) the troubled section would start
/// inside the ramp, where every overlay is rejected: sections are clipped to the plateau of the base profile, so
/// the levels are feasible and `at_nominal_feed` is a co-simulated error, not the penalty.
#[test]
fn feedrate_stage_has_feasible_levels_on_the_short_job() {
    let dir = scratch("fcli-short");
    let jp = lowered_job(&dir, 10.0, false);
    let mut fp = FeedrateParams::default();
    fp.troubled.threshold = 10e-6;
    fp.nelder_mead.max_evaluations = 2;
    fp.recompensation_iterations = 1;
    let s = run_inproc_all(&jp, &dir, "flexible", "analytic", 2, Some(fp)).unwrap();
    let evals = evaluations(&s);
    assert!(!evals.is_empty());
    assert!(
        evals.iter().any(|e| e.2.is_some()),
        "at least one feasible level: {evals:?} on {:?}",
        sections_m(&s)
    );
    let at = s.feedrate.as_ref().unwrap().at_nominal_feed;
    assert!(
        at.expect("at_nominal_feed").0
            <= s.stages["compensated"].accumulated_error_mm2 * (1.0 + 1e-12),
        "at_nominal_feed is a co-simulated error: {at:?}"
    );
}
