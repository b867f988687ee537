//! Path compensation by mirroring on a small case (flexible robot, analytic cutter, in-process transport): the
//! first iterations reduce the accumulated error monotonically, the compensated stage removes most of it, and
//! the results of the earlier stage stay on disk.

use cosim_tests::*;

/// The short job with the paper's mirroring as the compensation law.
fn mirroring_job(out: &std::path::Path, extra: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(job("tests/jobs/short.toml")).unwrap();
    let jp = out.join("mirror.toml");
    std::fs::write(
        &jp,
        text.replace(
            "[path]",
            &format!("[compensation]\nmethod = \"mirror\"\n{extra}\n[path]"),
        ),
    )
    .unwrap();
    jp
}

#[test]
fn mirroring_converges_on_the_short_case() {
    let out = scratch("comp");
    let s = run_inproc_stages(&mirroring_job(&out, ""), &out, "flexible", "analytic", 3).unwrap();
    let acc: Vec<f64> = s.runs.iter().map(|r| r.accumulated_error_mm2).collect();
    assert!(acc.len() >= 2, "{acc:?}");
    assert!(
        acc[1] < 0.5 * acc[0],
        "first mirroring iteration halves the accumulated error at least: {acc:?}"
    );
    let initial = &s.stages["initial"];
    let comp = &s.stages["compensated"];
    // Over the whole nominal engagement, entry and exit transients included (which mirroring cannot remove),
    // the compensated stage keeps under 30 % of the accumulated error (measured: 22 %).
    assert!(
        comp.accumulated_error_mm2 < 0.3 * initial.accumulated_error_mm2,
        "{acc:?}"
    );
    assert!(comp.cord_error_um < initial.cord_error_um);
    let g = s.gains.acc_vs_initial.unwrap();
    assert!(g > 0.7, "gain {g}");
    let r = s.station_range_mm.expect("station range");
    assert!(
        (r[0] - 2.0).abs() < 1e-6 && (r[1] - 18.0).abs() < 1e-6,
        "the nominal engagement of the short job: {r:?}"
    );
    assert!(comp
        .gains
        .is_some_and(|g| g.acc_vs_initial == s.gains.acc_vs_initial));
    for f in ["run_initial.csv", "run_compensated.csv", "summary.json"] {
        assert!(out.join(f).exists(), "{f} written");
    }
}

/// ‖mean e‖ over the middle third of the cutting interval of a run CSV: the quasi-static (steady-state)
/// deflection of the cut; the vibration of the low modes averages out.
fn steady_state_error(path: &std::path::Path) -> f64 {
    let text = std::fs::read_to_string(path).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (ex, cut) = (col("error_x_m"), col("in_cut"));
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let a = rows.iter().position(|r| r[cut] == 1.0).unwrap();
    let b = rows.iter().rposition(|r| r[cut] == 1.0).unwrap();
    let (lo, hi) = (a + (b - a) / 3, a + 2 * (b - a) / 3);
    let mean: Vec<f64> = (0..3)
        .map(|k| rows[lo..hi].iter().map(|r| r[ex + k]).sum::<f64>() / (hi - lo) as f64)
        .collect();
    (mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2]).sqrt()
}

#[test]
fn mirroring_converges_monotonically_on_the_steady_state_error() {
    // Under-relaxed (λ = 0.6) so that several iterations are needed and the monotone decrease is visible.
    let out = scratch("comp-ss");
    let jp = mirroring_job(&out, "relaxation = 0.6\n");
    let s = run_inproc_stages(&jp, &out, "flexible", "analytic", 3).unwrap();
    let mut e = vec![steady_state_error(&out.join("run_initial.csv"))];
    for it in 1..s.runs.len() {
        e.push(steady_state_error(
            &out.join(format!("run_compensated_{it:02}.csv")),
        ));
    }
    assert!(e.len() >= 3, "at least two mirroring iterations ran: {e:?}");
    for w in e.windows(2) {
        assert!(
            w[1] < w[0],
            "steady-state error decreases at every iteration: {e:?}"
        );
    }
    assert!(
        e[e.len() - 1] < 0.15 * e[0],
        "≥ 85 % of the steady-state error removed: {e:?}"
    );
}

/// A cutter engine that works for the first run and fails in the second (test double).
struct FailsOnSecondRun {
    inner: Box<dyn cutter_proc::CutterEngine>,
    runs: u32,
}

impl cutter_proc::CutterEngine for FailsOnSecondRun {
    fn name(&self) -> &'static str {
        "fails-on-second-run"
    }
    fn reset(&mut self, dt: f64) {
        self.runs += 1;
        self.inner.reset(dt);
    }
    fn step(
        &mut self,
        s: &cutter_proc::ToolState,
    ) -> Result<cutter_proc::CutResult, cutter_proc::CutterError> {
        if self.runs >= 2 && s.time > 0.05 {
            return Err(cutter_proc::CutterError::InvalidInput {
                time: s.time,
                reason: "injected failure".into(),
            });
        }
        self.inner.step(s)
    }
}

#[test]
fn outputs_of_earlier_stages_survive_a_later_failure() {
    use ipc_types::{inproc, serve, Endpoint, WaitConfig};
    use optimiser_proc::workflow::{prepare_trajectory, Workflow, WorkflowParams};
    let out = scratch("survive");
    let jp = job("tests/jobs/short.toml");
    let (j, src) = job::Job::load(&jp).unwrap();
    let (traj, _) = prepare_trajectory(&j, &src).unwrap();
    let robot = robot_proc::setup::model_from_job(&j, job::RobotModel::Rigid).unwrap();
    let check = cutter_proc::checks::check_job(&j, &src).unwrap();
    let engine = cutter_proc::setup::engine_from_job(&j, job::Engine::Analytic).unwrap();
    let engine: Box<dyn cutter_proc::CutterEngine> = Box::new(FailsOnSecondRun {
        inner: engine,
        runs: 0,
    });
    let [o, r, c] = inproc::inproc_set();
    let wait = WaitConfig::default();
    let rt = std::thread::spawn(move || {
        serve(
            &mut Endpoint::new(r, wait),
            &mut robot_proc::node::RobotLoop::new(robot),
        )
        .is_ok()
    });
    let ct = std::thread::spawn(move || {
        serve(
            &mut Endpoint::new(c, wait),
            &mut cutter_proc::node::CutterLoop::new(engine, check),
        )
    });
    let mut cosim = optimiser_proc::Cosim::connect(Endpoint::new(o, wait)).unwrap();
    let err = {
        let mut wf = Workflow::new(
            &mut cosim,
            "short.toml",
            &j,
            &out,
            WorkflowParams::from_job(&j),
        );
        let initial = wf.initial(&traj).unwrap();
        wf.compensated(initial).unwrap_err()
    };
    // The cutter thread failed; tell the robot thread to stop (as the binaries do through Abort).
    let cutter_err = ct.join().unwrap().unwrap_err();
    assert!(
        cutter_err.to_string().contains("injected failure"),
        "{cutter_err}"
    );
    cosim.endpoint().send_abort(1, "optimiser: test over");
    drop(cosim);
    let _ = rt.join();
    assert!(
        err.to_string().contains("cutter"),
        "the failure names the cutter: {err}"
    );
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(
        summary.contains("\"initial\"") && !summary.contains("\"compensated\": {"),
        "{summary}"
    );
    let csv = std::fs::read_to_string(out.join("run_initial.csv")).unwrap();
    assert!(csv.lines().count() > 1000);
    // The figures of the finished stage were drawn before the failure.
    for f in ["error_along_s", "error_distribution", "speed_profile"] {
        for ext in ["svg", "png"] {
            let p = out.join(format!("{f}.{ext}"));
            assert!(
                std::fs::metadata(&p).is_ok_and(|m| m.len() > 0),
                "{} kept",
                p.display()
            );
        }
    }
}
