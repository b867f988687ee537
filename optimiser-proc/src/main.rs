//! optimiser-proc: CLI and glue around the optimiser library.

mod cli;

use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use ipc_types::job::Job;
use ipc_types::process::{abort_peers, init_tracing, interrupt_flag, print_error};
use ipc_types::{exit_code, iox::IoxTransport, CosimError, Endpoint, Role, WaitConfig};
use optimiser_proc::record::write_file;
use optimiser_proc::stages::{
    prepare_trajectory, stages_table, window_study_table, StageError, Summary, Workflow,
    WorkflowParams,
};
use optimiser_proc::workflow::prepare;
use optimiser_proc::Cosim;

use cli::{Cli, Command};

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_tracing(&cli.log_level);
    ExitCode::from(real_main(cli) as u8)
}

fn fail(prefix: Option<&str>, code: i32, err: &dyn std::error::Error) -> i32 {
    ipc_types::process::fail(Role::Optimiser, prefix, code, err)
}

fn real_main(cli: Cli) -> i32 {
    match cli.command {
        Command::Check { job } => {
            match Job::load(&job).and_then(|(j, src)| prepare(&j, &src).map(|p| (j, p))) {
                Ok((j, plan)) => {
                    println!(
                        "{}: ok ({} steps of {} s, feed {:.2} mm/s, reachable)",
                        job.display(),
                        plan.setpoints.len(),
                        j.dt(),
                        j.feed_rate() * 1e3
                    );
                    exit_code::OK
                }
                Err(e) => fail(None, exit_code::BAD_INPUT, &e),
            }
        }
        Command::Setpoints { job, out } => {
            let plan = match Job::load(&job).and_then(|(j, src)| prepare(&j, &src)) {
                Ok(p) => p,
                Err(e) => return fail(None, exit_code::BAD_INPUT, &e),
            };
            let mut text = String::from(ipc_types::csv::SETPOINT_COLUMNS);
            text.push('\n');
            for sp in &plan.setpoints {
                text.push_str(&ipc_types::csv::setpoint_row(sp));
                text.push('\n');
            }
            match write_file(&out, &text) {
                Ok(()) => exit_code::OK,
                Err(e) => {
                    eprintln!("optimiser-proc: error: cannot write {}: {e}", out.display());
                    exit_code::RUN_FAILED
                }
            }
        }
        Command::Run {
            job,
            prefix,
            out,
            deadline_s,
            startup_s,
            spin_us,
            quiet,
            until,
            windows_ms,
            feed_bounds,
            max_evaluations,
            cycle_time_weight,
        } => {
            if !(cycle_time_weight.is_finite() && (0.0..=100.0).contains(&cycle_time_weight)) {
                eprintln!("optimiser-proc: error: --cycle-time-weight {cycle_time_weight}: allowed 0..=100");
                return exit_code::BAD_INPUT;
            }
            if windows_ms.is_empty()
                || windows_ms
                    .iter()
                    .any(|w| !(w.is_finite() && *w >= 0.0 && *w <= 10_000.0))
            {
                eprintln!("optimiser-proc: error: --windows-ms {windows_ms:?}: each window must be in [0, 10000] ms");
                return exit_code::BAD_INPUT;
            }
            if feed_bounds.len() != 2
                || !(feed_bounds[0] > 0.0
                    && feed_bounds[0] <= 1.0
                    && feed_bounds[1] >= 1.0
                    && feed_bounds[1] <= 5.0
                    && feed_bounds[0] < feed_bounds[1])
            {
                eprintln!("optimiser-proc: error: --feed-bounds {feed_bounds:?}: need lo,hi with 0 < lo ≤ 1 ≤ hi ≤ 5 and lo < hi");
                return exit_code::BAD_INPUT;
            }
            if !(1..=10_000).contains(&max_evaluations) {
                eprintln!(
                    "optimiser-proc: error: --max-evaluations {max_evaluations}: allowed 1..=10000"
                );
                return exit_code::BAD_INPUT;
            }
            let mut fp = optimiser_proc::stages::FeedrateParams {
                bounds: [feed_bounds[0], feed_bounds[1]],
                cycle_time_weight,
                ..Default::default()
            };
            fp.nelder_mead.max_evaluations = max_evaluations;
            let windows: Vec<f64> = windows_ms.iter().map(|w| w * 1e-3).collect();
            if let Err(e) = ipc_types::names::validate_prefix(&prefix) {
                eprintln!("optimiser-proc: error: {e}");
                return exit_code::BAD_INPUT;
            }
            for (name, v) in [("--deadline-s", deadline_s), ("--startup-s", startup_s)] {
                if !(v.is_finite() && v > 0.0 && v <= 3600.0) {
                    eprintln!("optimiser-proc: error: {name} {v} outside (0, 3600] s");
                    return exit_code::BAD_INPUT;
                }
            }
            let flag = match interrupt_flag() {
                Ok(f) => f,
                Err(e) => {
                    eprintln!("optimiser-proc: error: {e}");
                    return exit_code::RUN_FAILED;
                }
            };
            let stages = ["initial", "compensated", "optimised"];
            let Some(last) = stages.iter().position(|s| *s == until) else {
                eprintln!("optimiser-proc: error: --until {until:?}: allowed initial, compensated, optimised");
                return exit_code::BAD_INPUT;
            };
            let job_file = job.display().to_string();
            let (job, traj) = match Job::load(&job)
                .and_then(|(j, src)| prepare_trajectory(&j, &src).map(|p| (j, p.0)))
            {
                Ok(x) => x,
                Err(e) => return fail(Some(&prefix), exit_code::BAD_INPUT, &e),
            };
            let transport = match IoxTransport::new(&prefix, Role::Optimiser) {
                Ok(t) => t,
                Err(e) => return fail(None, exit_code::RUN_FAILED, &e),
            };
            let wait = WaitConfig {
                deadline: Duration::from_secs_f64(deadline_s),
                startup_deadline: Duration::from_secs_f64(startup_s),
                spin: Duration::from_micros(spin_us),
                ..Default::default()
            };
            let ep = Endpoint::new(transport, wait).with_interrupt(flag);
            let mut cosim = match Cosim::connect(ep) {
                Ok(c) => c,
                Err(e) => {
                    let code = e.exit_code();
                    print_error("optimiser-proc", &e);
                    abort_peers(&prefix, Role::Optimiser, code, &format!("optimiser: {e}"));
                    return code;
                }
            };
            let mut params = WorkflowParams::from_job(&job);
            params.compensate = last >= 1;
            params.optimise = last >= 2;
            let opts = RunOptions {
                params,
                quiet,
                feedrate: fp,
                windows,
            };
            let result = run_stages(&mut cosim, &job_file, &job, &traj, &out, &opts);
            match result {
                Ok(summary) => {
                    print!("{}", window_study_table(&summary));
                    print!("{}", stages_table(&summary));
                    println!("results in {}", out.display());
                    match cosim.shutdown() {
                        Ok(()) => exit_code::OK,
                        Err(e) => fail(None, exit_code::RUN_FAILED, &e),
                    }
                }
                Err(e) => {
                    let code = e.exit_code();
                    print_error("optimiser-proc", &e);
                    if !matches!(e, StageError::Cosim(CosimError::PeerAborted { .. })) {
                        cosim
                            .endpoint()
                            .send_abort(code, &format!("optimiser: {e}"));
                    }
                    code
                }
            }
        }
    }
}

/// What `run` does beyond the job.
struct RunOptions {
    params: WorkflowParams,
    quiet: bool,
    feedrate: optimiser_proc::stages::FeedrateParams,
    windows: Vec<f64>,
}

/// The stages up to `params`' last one, with progress lines on stderr.
fn run_stages<T: ipc_types::Transport>(
    cosim: &mut Cosim<T>,
    job_file: &str,
    job: &Job,
    traj: &trajectory::Trajectory,
    out: &std::path::Path,
    opts: &RunOptions,
) -> Result<Summary, StageError> {
    let (params, quiet, windows) = (opts.params, opts.quiet, &opts.windows);
    let mut fp = opts.feedrate;
    let mut wf = Workflow::new(cosim, job_file, job, out, params);
    // A bar over the co-simulations, up to the most the stages may run (the mirroring and the Nelder–Mead
    // search stop earlier when they no longer improve), with one line per co-simulation above it.
    let per_window = if params.optimise {
        fp.nelder_mead.max_evaluations * (1 + fp.recompensation_iterations)
    } else {
        0
    };
    let most =
        1 + if params.compensate {
            params.compensation.max_iterations
        } else {
            0
        } + windows.len().max(1) * per_window;
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(most as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{msg:<42} [{bar:30}] {pos}/{len} co-simulations at most")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.enable_steady_tick(Duration::from_millis(200));
    let lines = bar.clone();
    wf.on_run = Box::new(move |r| {
        lines.inc(1);
        if quiet {
            return;
        }
        let line = format!(
            "{:<12} #{:<3} cord {:8.1} µm  accumulated {:10.5} mm²  below threshold {:5.1} %  ({:.1} s)",
            r.stage,
            r.iteration,
            r.cord_error_um,
            r.accumulated_error_mm2,
            r.share_below_threshold * 100.0,
            r.wall_s
        );
        // Not on a terminal the bar draws nothing, and would swallow its lines too.
        if lines.is_hidden() {
            eprintln!("{line}");
        } else {
            lines.println(line);
        }
    });
    bar.set_message("initial run");
    let initial = wf.initial(traj)?;
    let mut shown = vec![("initial", initial.clone())];
    if params.compensate {
        bar.set_message("path compensation (mirroring)");
        let comp = wf.compensated(&initial)?;
        shown.push(("compensated", comp.clone()));
        if params.optimise {
            bar.set_message("feedrate optimisation in troubled areas");
            fp.troubled.threshold = params.metrics.threshold_m;
            let opt = if windows.len() > 1 {
                wf.window_study(&comp, &fp, windows)?.0
            } else {
                fp.window = windows[0];
                wf.optimised(&comp, &fp)?
            };
            shown.push(("optimised", opt));
        }
    }
    bar.finish_and_clear();
    // The corrected program, once a correction stage ran.
    if let [_, .., (name, last)] = shown.as_slice() {
        wf.export(name, last)?;
    }
    // (The figures were drawn after each stage.)
    wf.write_summary()?;
    Ok(wf.summary.clone())
}
