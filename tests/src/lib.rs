//! Harness of the coupling tests: where the binaries are, running process sets with a watchdog, finding
//! shared-memory leftovers of a prefix, and running the three components over the in-process transport.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use ipc_types::{inproc, serve, Endpoint, WaitConfig};
use job::Job;

/// Workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Path of a workspace binary next to the running test executable (built by `cargo test --workspace`).
pub fn bin(name: &str) -> Result<PathBuf> {
    let exe = std::env::current_exe()?;
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .ok_or_else(|| anyhow!("no target dir"))?;
    let p = dir.join(name);
    if !p.exists() {
        bail!(
            "{} not built: run `cargo test --workspace` (or `cargo build --workspace`) first",
            p.display()
        );
    }
    Ok(p)
}

/// The optimiser's receive timing, as in the binary (`--spin-us 0`): it is off the critical path.
fn optimiser_wait(wait: WaitConfig) -> WaitConfig {
    WaitConfig {
        spin: Duration::ZERO,
        ..wait
    }
}

/// The receive timing of an in-process set's robot and cutter: no spinning, as the binaries' while a run
/// shares the cores with other sets (`Control::shared`). The test harness runs its tests' sets side by side on
/// the machine's cores; spinning threads would take the cores from the ones working (`tests/tests/ilc.rs` took
/// 3× longer on 2 cores). Only the timing depends on it, never a result.
pub fn inproc_wait() -> WaitConfig {
    WaitConfig {
        spin: Duration::ZERO,
        ..WaitConfig::default()
    }
}

/// The cutter engine named as on the command line (`dexel`, `analytic`).
fn cutter_engine_named(name: &str) -> Result<job::Engine> {
    <job::Engine as clap::ValueEnum>::from_str(name, false)
        .map_err(|e| anyhow!("cutter engine {name:?}: {e}"))
}

/// The robot model named as on the command line (`flexible`, `rigid`).
fn robot_model_named(name: &str) -> Result<job::RobotModel> {
    <job::RobotModel as clap::ValueEnum>::from_str(name, false)
        .map_err(|e| anyhow!("robot model {name:?}: {e}"))
}

/// A bundled job file.
pub fn job(rel: &str) -> PathBuf {
    root().join(rel)
}

/// A fresh prefix for one test.
pub fn prefix(tag: &str) -> String {
    format!("t{tag}{}", ipc_types::names::fresh_prefix())
}

/// A fresh scratch folder.
pub fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "cosim-test-{tag}-{}",
        ipc_types::names::fresh_prefix()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// Files of the co-simulation `prefix` left in `/dev/shm` or `/tmp/iceoryx2`.
pub fn leftovers(prefix: &str) -> Vec<String> {
    let fp = ipc_types::names::file_prefix(prefix);
    let mut out = Vec::new();
    for dir in ["/dev/shm", "/tmp/iceoryx2"] {
        visit(Path::new(dir), &fp, &mut out);
    }
    out
}

fn visit(dir: &Path, fp: &str, out: &mut Vec<String>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with(fp))
        {
            out.push(p.display().to_string());
        }
        if p.is_dir() {
            visit(&p, fp, out);
        }
    }
}

/// Spawn a command with piped output in its own process group.
pub fn spawn(cmd: &mut Command) -> Result<Child> {
    use std::os::unix::process::CommandExt;
    cmd.stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0);
    cmd.spawn().with_context(|| format!("spawning {cmd:?}"))
}

/// Wait for a child with a watchdog: past `limit` it is killed and the test fails instead of hanging.
pub fn wait_limit(mut child: Child, limit: Duration) -> Result<(Output, Duration)> {
    let t0 = Instant::now();
    loop {
        if child.try_wait()?.is_some() {
            return Ok((child.wait_with_output()?, t0.elapsed()));
        }
        if t0.elapsed() > limit {
            let _ = Command::new("kill")
                .args(["-s", "KILL", "--", &format!("-{}", child.id())])
                .status();
            let out = child.wait_with_output()?;
            bail!(
                "watchdog: still running after {limit:?}; stderr: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Send a signal (e.g. "INT", "KILL") to a process.
pub fn signal(pid: u32, sig: &str) -> Result<ExitStatus> {
    Ok(Command::new("kill")
        .args([&format!("-{sig}"), &pid.to_string()])
        .status()?)
}

/// Exit code of an output (signals → 128 + n is not reported by Rust; None stays None).
pub fn code(o: &Output) -> Option<i32> {
    o.status.code()
}

/// stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Run the launcher on a job and return its output.
pub fn launch(job: &Path, out: &Path, extra: &[&str], limit: Duration) -> Result<Output> {
    let mut cmd = Command::new("bash");
    cmd.arg(root().join("scripts/cosim.sh"))
        .arg("--job")
        .arg(job)
        .arg("--out")
        .arg(out)
        .arg("--no-build");
    cmd.args(extra);
    cmd.env(
        "COSIM_BIN_DIR",
        bin("robot-proc")?
            .parent()
            .ok_or_else(|| anyhow!("bin dir"))?,
    );
    Ok(wait_limit(spawn(&mut cmd)?, limit)?.0)
}

/// The three components of a job as threads of this process over the in-process transport, each built from
/// the job as its binary builds it (the robot's and the cutter's own checks included, reported in the
/// handshake), the optimiser connected.
pub struct InprocSet {
    /// The job.
    pub job: Job,
    /// The job's nominal trajectory.
    pub trajectory: trajectory::Trajectory,
    /// The optimiser's side of the set.
    pub cosim: optimiser_proc::Cosim<inproc::InprocTransport>,
    job_file: String,
    robot: std::thread::JoinHandle<Result<()>>,
    cutter: std::thread::JoinHandle<Result<()>>,
}

impl InprocSet {
    /// Start the set for the job file with the named robot model ("rigid", "flexible", or
    /// "flexible:<model file>" relative to the repository root) and cutting engine.
    pub fn start(job_path: &Path, robot_model: &str, cutter_engine: &str) -> Result<Self> {
        Self::start_with(
            job_path,
            robot_model,
            cutter_engine,
            robot_proc::node::Coupling::Strong,
        )
    }

    /// [`Self::start`] with the robot's coupling to the cutter.
    pub fn start_with(
        job_path: &Path,
        robot_model: &str,
        cutter_engine: &str,
        coupling: robot_proc::node::Coupling,
    ) -> Result<Self> {
        let (job, src) = Job::load(job_path)?;
        let (trajectory, _) = optimiser_proc::workflow::prepare_trajectory(&job, &src)?;
        let robot = match robot_model.split_once(':') {
            Some((model, file)) => robot_proc::setup::model_from_job_with(
                &job,
                robot_model_named(model)?,
                Some(&root().join(file)),
            )?,
            None => robot_proc::setup::model_from_job(&job, robot_model_named(robot_model)?)?,
        };
        let checked = robot_proc::checks::check_reach(&job, &src)?;
        let check = cutter_proc::checks::check_job(&job, &src)?;
        let engine =
            cutter_proc::setup::engine_from_job(&job, cutter_engine_named(cutter_engine)?)?;
        let [o, r, c] = inproc::inproc_set();
        let wait = inproc_wait();
        let lengths = robot_proc::tool_length::ToolLengths::from_job(&job);
        let robot = std::thread::spawn(move || {
            let mut ep = Endpoint::new(r, wait);
            let mut node = robot_proc::node::RobotLoop::with_check(robot, checked);
            node.tool_lengths = lengths;
            node.coupling = coupling;
            serve(&mut ep, &mut node).map_err(|e| anyhow!("robot: {e}"))
        });
        let cutter = std::thread::spawn(move || {
            let mut ep = Endpoint::new(c, wait);
            serve(
                &mut ep,
                &mut cutter_proc::node::CutterLoop::new(engine, check),
            )
            .map_err(|e| anyhow!("cutter: {e}"))
        });
        let cosim = optimiser_proc::Cosim::connect(Endpoint::new(o, optimiser_wait(wait)))?;
        Ok(Self {
            job,
            trajectory,
            cosim,
            job_file: job_path.display().to_string(),
            robot,
            cutter,
        })
    }

    /// A workflow over this set writing into `out`.
    pub fn workflow(
        &mut self,
        out: &Path,
        params: optimiser_proc::workflow::WorkflowParams,
    ) -> optimiser_proc::workflow::Workflow<'_, inproc::InprocTransport> {
        let file = self.job_file.clone();
        optimiser_proc::workflow::Workflow::new(&mut self.cosim, &file, &self.job, out, params)
    }

    /// The optimiser's side only, the robot and cutter threads left running until its shutdown (a helper set
    /// of `optimiser_proc::workflow::sets`, joined in its own thread).
    pub fn into_cosim(self) -> optimiser_proc::Cosim<inproc::InprocTransport> {
        self.cosim
    }

    /// Shut the set down and join its threads.
    pub fn finish(self) -> Result<()> {
        self.cosim.shutdown()?;
        self.robot
            .join()
            .map_err(|_| anyhow!("robot thread panicked"))??;
        self.cutter
            .join()
            .map_err(|_| anyhow!("cutter thread panicked"))??;
        Ok(())
    }
}

/// Run a job's initial stage in-process ([`InprocSet`]), writing the same results as
/// `optimiser-proc run --until initial`. Returns the summary.
pub fn run_inproc(
    job_path: &Path,
    out: &Path,
    robot_model: &str,
    cutter_engine: &str,
) -> Result<optimiser_proc::workflow::summary::Summary> {
    let mut set = InprocSet::start(job_path, robot_model, cutter_engine)?;
    let params = optimiser_proc::workflow::WorkflowParams::from_job(&set.job);
    let summary = {
        let traj = set.trajectory.clone();
        let mut wf = set.workflow(out, params);
        wf.initial(&traj)?;
        wf.summary.clone()
    };
    set.finish()?;
    Ok(summary)
}

/// The initial run of a job without any transport: the robot model and the cutter engine called in turn in
/// one thread, with the same message conversions and recording as the co-simulation — the compute floor of the
/// transport benchmark. Returns (steps, wall seconds of the run).
pub fn run_direct(job_path: &Path, robot_model: &str, cutter_engine: &str) -> Result<(u64, f64)> {
    use ipc_types::{Header, Role};
    use robot_proc::node::{command, tcp_state, wrench};
    let (job, src) = Job::load(job_path)?;
    let (_, plan) = optimiser_proc::workflow::prepare_trajectory(&job, &src)?;
    let mut robot = robot_proc::setup::model_from_job(&job, robot_model_named(robot_model)?)?;
    let mut engine =
        cutter_proc::setup::engine_from_job(&job, cutter_engine_named(cutter_engine)?)?;
    let sps = &plan.setpoints;
    let Some(first) = sps.first() else {
        return Ok((0, 0.0));
    };
    let t0 = Instant::now();
    engine.reset(plan.dt);
    let mut tcp = Vec::with_capacity(sps.len());
    let mut force = Vec::with_capacity(sps.len());
    let mut sample = robot.start(&command(first), plan.dt)?;
    for (n, sp) in sps.iter().enumerate() {
        let t = tcp_state(
            Header::new(Role::Robot, 1, n as u64, sp.header.time),
            &sample,
            sp.machine,
        );
        let r = engine.step(&cutter_proc::node::tool_state(&t))?;
        let f = cutter_proc::node::milling_force(
            Header::new(Role::Cutter, 1, n as u64, sp.header.time),
            &r,
        );
        tcp.push(t);
        force.push(f);
        if let Some(next) = sps.get(n + 1) {
            sample = robot.step(&command(next), &wrench(&f))?;
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    std::hint::black_box((&tcp, &force));
    Ok((sps.len() as u64, wall))
}

/// Run the workflow stages (initial + compensation) in-process on a job; returns the summary.
pub fn run_inproc_stages(
    job_path: &Path,
    out: &Path,
    robot_model: &str,
    cutter_engine: &str,
    max_iterations: usize,
) -> Result<optimiser_proc::workflow::summary::Summary> {
    run_inproc_all(
        job_path,
        out,
        robot_model,
        cutter_engine,
        max_iterations,
        None,
    )
}

/// [`run_inproc_stages`] followed by the feedrate stage when `feedrate` is given.
pub fn run_inproc_all(
    job_path: &Path,
    out: &Path,
    robot_model: &str,
    cutter_engine: &str,
    max_iterations: usize,
    feedrate: Option<optimiser_proc::workflow::optimised::FeedrateParams>,
) -> Result<optimiser_proc::workflow::summary::Summary> {
    run_inproc_with(job_path, out, robot_model, cutter_engine, feedrate, |p| {
        p.compensation.max_iterations = max_iterations;
    })
}

/// [`run_inproc_all`] with the job's workflow settings changed by `tune` (the iteration cap stays the
/// job's unless `tune` sets it).
pub fn run_inproc_with(
    job_path: &Path,
    out: &Path,
    robot_model: &str,
    cutter_engine: &str,
    feedrate: Option<optimiser_proc::workflow::optimised::FeedrateParams>,
    tune: impl FnOnce(&mut optimiser_proc::workflow::WorkflowParams),
) -> Result<optimiser_proc::workflow::summary::Summary> {
    let mut set = InprocSet::start(job_path, robot_model, cutter_engine)?;
    let mut params = optimiser_proc::workflow::WorkflowParams::from_job(&set.job);
    tune(&mut params);
    let summary = {
        let traj = set.trajectory.clone();
        let mut wf = set.workflow(out, params);
        let initial = wf.initial(&traj)?;
        let comp = wf.compensated(initial)?;
        match feedrate {
            Some(fp) => {
                let opt = wf.optimised(&comp, &fp)?;
                wf.export(job::Stage::Optimised, &opt)?;
            }
            None => wf.export(job::Stage::Compensated, &comp)?,
        }
        wf.summary.clone()
    };
    set.finish()?;
    Ok(summary)
}
