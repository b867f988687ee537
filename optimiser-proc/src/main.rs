//! optimiser-proc: CLI and glue around the optimiser library.

mod cli;

use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use ipc_types::process::{abort_peers, print_error};
use ipc_types::{exit_code, iox::IoxTransport, CosimError, Endpoint, Role};
use job::peer::{init_tracing, interrupt_flag};
use job::{Job, JobSource, Stage};
use optimiser_proc::config::RunSettings;
use optimiser_proc::record::write_file;
use optimiser_proc::workflow::sets::{Connect, HelperSets, Speculate};
use optimiser_proc::workflow::summary::{stages_table, window_study_table, Summary};
use optimiser_proc::workflow::{checked_trajectory, prepare_trajectory, StageError, Workflow};
use optimiser_proc::Cosim;
use trajectory::Trajectory;

use cli::{Cli, Command, ConnectArgs, RunArgs};

fn main() -> ExitCode {
    ipc_types::process::bound_heap_retention();
    let cli = Cli::parse();
    init_tracing(&cli.log_level);
    ExitCode::from(real_main(cli) as u8)
}

fn fail(prefix: Option<&str>, code: i32, err: &dyn std::error::Error) -> i32 {
    ipc_types::process::fail(Role::Optimiser, prefix, code, err)
}

fn real_main(cli: Cli) -> i32 {
    match cli.command {
        Command::Check { connect } => match connect_set(&connect) {
            Ok((job, src, traj, cosim)) => report_check(&job, &src, &traj, cosim),
            Err(code) => code,
        },
        Command::Validate { job } => {
            match Job::load(&job).and_then(|(j, src)| j.trajectory(&src)) {
                Ok(_) => exit_code::OK,
                Err(e) => fail(None, exit_code::BAD_INPUT, &e),
            }
        }
        Command::Setpoints { job, out } => {
            let plan = match Job::load(&job).and_then(|(j, src)| prepare_trajectory(&j, &src)) {
                Ok((_, p)) => p,
                Err(e) => return fail(None, exit_code::BAD_INPUT, &e),
            };
            match write_file(&out, &plan.setpoints_csv()) {
                Ok(()) => exit_code::OK,
                Err(e) => {
                    eprintln!("optimiser-proc: error: cannot write {}: {e}", out.display());
                    exit_code::RUN_FAILED
                }
            }
        }
        Command::Run { connect, run } => {
            // The options are checked before the job is even read, so that a bad flag is named first.
            if let Err(e) = run.validate() {
                eprintln!("optimiser-proc: error: {e}");
                return exit_code::BAD_INPUT;
            }
            // An unwritable results folder is bad input found before the first co-simulation; the peers,
            // already started by the launcher, are told.
            if let Err(e) = probe_out(&run.out) {
                eprintln!("optimiser-proc: error: {e}");
                if ipc_types::names::validate_prefix(&connect.prefix).is_ok() {
                    abort_peers(
                        &connect.prefix,
                        Role::Optimiser,
                        exit_code::BAD_INPUT,
                        &format!("optimiser: {e}"),
                    );
                }
                return exit_code::BAD_INPUT;
            }
            let (job, src, traj, mut cosim) = match connect_set(&connect) {
                Ok(x) => x,
                Err(code) => return code,
            };
            let settings = run.settings(&job);
            let job_file = src.file.clone();
            let helpers = match helper_sets(&connect, run.jobs, run.speculate) {
                Ok(h) => h,
                Err(e) => {
                    let code = e.exit_code();
                    print_error("optimiser-proc", &e);
                    cosim
                        .endpoint()
                        .send_abort(code, &format!("optimiser: {e}"));
                    return code;
                }
            };
            let result = run_stages(&mut cosim, helpers, &job_file, &job, &traj, &run, &settings);
            match result {
                Ok(summary) => {
                    print!("{}", window_study_table(&summary));
                    print!("{}", stages_table(&summary));
                    println!("results in {}", run.out.display());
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

/// Create the results folder `out` and write (then remove) a probe file in it: the message naming the folder
/// on `Err`.
fn probe_out(out: &std::path::Path) -> Result<(), String> {
    let bad = |e: std::io::Error| {
        format!(
            "--out {}: cannot write the results there: {e}",
            out.display()
        )
    };
    std::fs::create_dir_all(out).map_err(bad)?;
    let probe = out.join(format!(".optimiser-proc-probe-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(bad)?;
    std::fs::remove_file(&probe).map_err(bad)
}

/// Load the job, build its trajectory and join the process set: after the handshake the robot and the cutter
/// have checked the job they own. Every failure is printed and the peers told; `Err` carries the exit code.
fn connect_set(c: &ConnectArgs) -> Result<(Job, JobSource, Trajectory, Cosim<IoxTransport>), i32> {
    let wait = c.wait().map_err(|e| {
        eprintln!("optimiser-proc: error: {e}");
        exit_code::BAD_INPUT
    })?;
    let flag = interrupt_flag().map_err(|e| {
        eprintln!("optimiser-proc: error: {e}");
        exit_code::RUN_FAILED
    })?;
    let (job, src, traj) = Job::load(&c.job)
        .and_then(|(j, src)| checked_trajectory(&j, &src).map(|t| (j, src, t)))
        .map_err(|e| fail(Some(&c.prefix), exit_code::BAD_INPUT, &e))?;
    job.warn_program();
    let transport =
        IoxTransport::new(&c.prefix, Role::Optimiser).map_err(|e| fail(None, e.exit_code(), &e))?;
    let ep = Endpoint::new(transport, wait).with_interrupt(flag);
    let cosim = Cosim::connect(ep).map_err(|e| {
        let code = e.exit_code();
        print_error("optimiser-proc", &e);
        // A peer that aborted told the others already. A refusal is passed on: a peer that joined after the
        // refusing one sent its abort would otherwise wait for commands until its startup deadline.
        if !matches!(e, CosimError::PeerAborted { .. }) {
            abort_peers(&c.prefix, Role::Optimiser, code, &format!("optimiser: {e}"));
        }
        code
    })?;
    Ok((job, src, traj, cosim))
}

/// The helper process sets of `--jobs N` (prefixes P-2 … P-N), each joined by a thread of its own; `None` for
/// one set. A failure names its set; a set whose peer refused or that never answered is told to stop.
fn helper_sets(
    c: &ConnectArgs,
    jobs: u64,
    speculate: Speculate,
) -> Result<Option<HelperSets>, StageError> {
    if jobs < 2 {
        return Ok(None);
    }
    let wait = c.wait().map_err(StageError::Sets)?;
    let flag = interrupt_flag().map_err(|e| StageError::Sets(e.to_string()))?;
    let sets: Vec<(String, Connect<IoxTransport>)> = (2..=jobs)
        .map(|k| {
            let prefix = format!("{}-{k}", c.prefix);
            let name = format!("{k} (prefix {prefix})");
            let flag = flag.clone();
            let connect: Connect<IoxTransport> = Box::new(move || {
                let transport = IoxTransport::new(&prefix, Role::Optimiser)?;
                let ep = Endpoint::new(transport, wait).with_interrupt(flag);
                Cosim::connect(ep).inspect_err(|e| {
                    if !matches!(e, CosimError::PeerAborted { .. }) {
                        abort_peers(
                            &prefix,
                            Role::Optimiser,
                            e.exit_code(),
                            &format!("optimiser: {e}"),
                        );
                    }
                })
            });
            (name, connect)
        })
        .collect();
    HelperSets::spawn(sets, speculate).map(Some)
}

/// `check`: what each process found, then shut the set down.
fn report_check(job: &Job, src: &JobSource, traj: &Trajectory, cosim: Cosim<IoxTransport>) -> i32 {
    let [robot, cutter] = *cosim.reports();
    println!(
        "{}: ok\n  job: {} steps of {} s, path {:.1} mm, feed {:.2} mm/s",
        src.file,
        (traj.duration() / job.dt()).ceil() as u64 + 1,
        job.dt(),
        traj.path.length() * 1e3,
        job.feed_rate() * 1e3
    );
    println!(
        "  robot-proc: reachable ({} path samples checked)",
        robot.checked_samples
    );
    if let Some([lo, hi, drift]) = robot.gravity_sag {
        println!(
            "  robot-proc: static gravity sag {:.1} … {:.1} µm along the path (drift {:.1} µm), compensation: {}",
            lo * 1e6,
            hi * 1e6,
            drift * 1e6,
            job.gravity_compensation()
        );
    }
    match cutter.engagement {
        Some([a, b, d]) => println!(
            "  cutter-proc: tool meets the stock over s = {:.3} .. {:.3} mm, axial depth {:.3} mm",
            a * 1e3,
            b * 1e3,
            d * 1e3
        ),
        None => println!("  cutter-proc: no engagement reported"),
    }
    match cosim.shutdown() {
        Ok(()) => exit_code::OK,
        Err(e) => fail(None, exit_code::RUN_FAILED, &e),
    }
}

/// The stages up to the settings' last one, with progress lines on stderr.
fn run_stages<T: ipc_types::Transport>(
    cosim: &mut Cosim<T>,
    helpers: Option<HelperSets>,
    job_file: &str,
    job: &Job,
    traj: &trajectory::Trajectory,
    run: &RunArgs,
    settings: &RunSettings,
) -> Result<Summary, StageError> {
    let (params, quiet, windows) = (settings.workflow, run.quiet, &settings.windows);
    let fp = settings.feedrate;
    let out = &run.out;
    let mut wf = Workflow::new(cosim, job_file, job, out, params);
    wf.helpers = helpers;
    wf.feedrate = if windows.len() > 1 {
        windows
            .iter()
            .map(|w| optimiser_proc::workflow::optimised::FeedrateParams { window: *w, ..fp })
            .collect()
    } else {
        vec![fp]
    };
    // A bar over the co-simulations, up to the most the stages may run, with one line per co-simulation
    // above it.
    let most = settings.most_runs();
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
        let line = match r.stopped_at_mm {
            None => format!(
                "{:<12} #{:<3} cord {:8.1} µm  accumulated {:10.5} mm²  below threshold {:5.1} %  ({:.1} s)",
                r.stage.name(),
                r.iteration,
                r.cord_error_um,
                r.accumulated_error_mm2,
                r.share_below_threshold * 100.0,
                r.wall_s
            ),
            Some(at) => format!(
                "{:<12} #{:<3} stopped at s = {at:.1} mm: accumulated ≥ {:.5} mm², no better than the best  ({:.1} s)",
                r.stage.name(),
                r.iteration,
                r.accumulated_error_mm2,
                r.wall_s
            ),
        };
        // Not on a terminal the bar draws nothing, and would swallow its lines too.
        if lines.is_hidden() {
            eprintln!("{line}");
        } else {
            lines.println(line);
        }
    });
    bar.set_message("initial run");
    tracing::debug!("workflow started");
    // (Each stage's run is handed on, not kept: a long program holds the runs a stage still needs only.)
    let initial = wf.initial(traj)?;
    let mut last = None;
    if params.compensate {
        bar.set_message("path compensation");
        let comp = wf.compensated(initial)?;
        last = Some(if params.optimise {
            bar.set_message("feedrate optimisation in troubled areas");
            let opt = if windows.len() > 1 {
                wf.window_study(&comp, &fp, windows)?.0
            } else {
                wf.optimised(&comp, &fp)?
            };
            (Stage::Optimised, opt)
        } else {
            (Stage::Compensated, comp)
        });
    }
    bar.finish_and_clear();
    // The corrected program, once a correction stage ran.
    if let Some((stage, last)) = &last {
        wf.export(*stage, last)?;
        tracing::debug!("export done");
    }
    // (The figures were drawn after each stage, on a thread of their own.)
    wf.finish_figures()?;
    wf.write_summary()?;
    Ok(wf.summary.clone())
}
