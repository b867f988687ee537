#!/usr/bin/env python3
"""Batches of co-simulation runs (issue 16): a list of self-contained runs, locally in up to N process sets at
once, or one run per task of a SLURM job array. `scripts/batch.sh` is the entry point; see its --help.

A run is one `scripts/cosim.sh` process set with its own service prefix and results folder. Each run's job is
first copied into the batch folder (`jobs/<run>/`, with its G-code program and STL stock, and the batch's job-key
overrides applied), so the folder holds every input the run read; the run is then launched from the batch folder
with that copy, and its outputs depend on nothing but the run (not on N, the order, the prefix or the folder).
"""

import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time

if sys.version_info < (3, 11):
    print("batch.sh: python 3.11 or later is needed (tomllib)", file=sys.stderr)
    sys.exit(2)

sys.dont_write_bytecode = True  # no __pycache__ in scripts/
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import batch_file  # noqa: E402
from batch_file import BatchError  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COSIM = os.path.join(ROOT, "scripts", "cosim.sh")
USAGE = """usage: scripts/batch.sh [MODE] [OPTIONS] BATCH.toml

modes (default: run the whole batch locally)
  --jobs N         run the batch in up to N process sets at once (default: the number of cores, nproc)
  --task K         run only the batch's run K (0-based, the order of --list): one SLURM array task
  --slurm FILE     write a SLURM job-array script to FILE: one array task per run, each running
                   `scripts/batch.sh --task $SLURM_ARRAY_TASK_ID ... BATCH.toml`; submit it with sbatch
  --index          gather the runs' records (status/*.json) into batch.json and batch.csv (after an array)
  --list           print the runs (index, name, job, parameters) and exit
options
  --out DIR        the batch folder (default: the batch file's [batch] out, else batch-<file stem>)
  --debug          use the debug build (default release)
  --no-build       do not run cargo build (default: build once before the first run)
  --sbatch OPT     with --slurm: an extra `#SBATCH OPT` line (repeatable), e.g. --sbatch --time=02:00:00
  -h, --help       this text

The batch folder holds, per run NAME: NAME/ (the run's results, as scripts/cosim.sh writes them),
jobs/NAME/ (the job it ran, with its program), logs/NAME.log (the process set's output), status/NAME.json
(status, exit code, wall time, headline figures); and batch.json / batch.csv, the index of all runs.
Exit code: 0 every run succeeded; 1 a run failed (each is named with its exit code; the others still run;
--index: not every run is recorded ok; --task: the run's own exit code);
2 bad batch file or option (with the file and line or the key), or a run's job refused before anything ran;
130 interrupted (every running set is stopped and cleaned, the index written).
"""


def log(msg):
    print(f"batch: {msg}", file=sys.stderr, flush=True)


def parse_cli(argv):
    o = {"mode": "run", "jobs": None, "task": None, "slurm": None, "out": None, "debug": False,
         "build": True, "sbatch": [], "batch": None}
    i = 0

    def value(flag):
        nonlocal i
        if i + 1 >= len(argv):
            raise BatchError(f"{flag} needs a value (see --help)")
        i += 1
        return argv[i]

    while i < len(argv):
        a = argv[i]
        if a in ("-h", "--help"):
            print(USAGE, end="")
            sys.exit(0)
        elif a == "--jobs":
            v = value(a)
            if not re.fullmatch(r"[0-9]+", v) or not 1 <= int(v) <= 1024:
                raise BatchError(f"--jobs {v!r}: allowed a whole number of process sets, 1 to 1024")
            o["jobs"] = int(v)
        elif a == "--task":
            v = value(a)
            if not re.fullmatch(r"[0-9]+", v):
                raise BatchError(f"--task {v!r}: allowed a run index 0, 1, … (see --list)")
            o["mode"], o["task"] = "task", int(v)
        elif a == "--slurm":
            o["mode"], o["slurm"] = "slurm", value(a)
        elif a == "--index":
            o["mode"] = "index"
        elif a == "--list":
            o["mode"] = "list"
        elif a == "--out":
            o["out"] = value(a)
        elif a == "--sbatch":
            o["sbatch"].append(value(a))
        elif a == "--debug":
            o["debug"] = True
        elif a == "--no-build":
            o["build"] = False
        elif a.startswith("-"):
            raise BatchError(f"unknown option {a} (see --help)")
        elif o["batch"] is None:
            o["batch"] = a
        else:
            raise BatchError(f"one batch file only: {o['batch']} and {a}")
        i += 1
    if o["batch"] is None:
        raise BatchError("no batch file given (see --help)")
    if o["jobs"] is not None and o["mode"] != "run":
        raise BatchError("--jobs is for a local batch, not with --task, --slurm, --index or --list")
    if o["sbatch"] and o["mode"] != "slurm":
        raise BatchError("--sbatch is for --slurm")
    return o


class Context:
    """Where things are: the batch folder, the binaries, the launcher's flags."""

    def __init__(self, cli, batch):
        self.batch = batch
        self.out = batch.out
        self.debug = cli["debug"]
        self.build = cli["build"]
        profile = "debug" if self.debug else "release"
        env_bin = os.environ.get("COSIM_BIN_DIR")
        target = os.environ.get("CARGO_TARGET_DIR") or os.path.join(ROOT, "target")
        self.bin = os.path.abspath(env_bin) if env_bin else os.path.join(os.path.abspath(target), profile)

    def path(self, *parts):
        return os.path.join(self.out, *parts)

    def rel(self, p):
        """`p` as the run sees it from the batch folder: relative inside it, absolute outside."""
        r = os.path.relpath(p, self.out)
        return p if r == ".." or r.startswith(".." + os.sep) else r


def build(ctx):
    if not ctx.build:
        return
    flags = [] if ctx.debug else ["--release"]
    cmd = ["cargo", "build", "-q", *flags, "-p", "robot-proc", "-p", "cutter-proc", "-p", "optimiser-proc"]
    if subprocess.run(cmd, cwd=ROOT).returncode != 0:
        log("build failed")
        sys.exit(1)


def prepare(ctx, run):
    """Write the run's job (and the files it reads) into jobs/<name>/; returns its path from the batch folder."""
    folder = ctx.path("jobs", run.name)
    shutil.rmtree(folder, ignore_errors=True)
    os.makedirs(folder)
    text, copies = batch_file.derive_job(ctx.batch, run)
    for src, name in copies:
        shutil.copyfile(src, os.path.join(folder, name))
    name = os.path.basename(run.job)
    with open(os.path.join(folder, name), "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
    return os.path.join("jobs", run.name, name)


def validate(ctx, runs):
    """Every run's job written and checked by `optimiser-proc validate` before anything runs (exit 2 if not)."""
    exe = os.path.join(ctx.bin, "optimiser-proc")
    if not os.path.isfile(exe):
        raise BatchError(f"{exe} not found: build it, or drop --no-build")
    bad = 0
    for run in runs:
        job = prepare(ctx, run)
        p = subprocess.run([exe, "validate", "--job", job], cwd=ctx.out, capture_output=True, text=True)
        if p.returncode != 0:
            bad += 1
            sys.stderr.write(p.stderr)
            changes = "".join(f", {k} = {json.dumps(v)}" for k, v in run.set.items())
            log(f"{ctx.batch.name}:{run.line}: run {run.name}: its job {job} (from {run.job_as_written}{changes}) "
                f"is refused (optimiser-proc validate: exit code {p.returncode})")
    if bad:
        sys.exit(2)


def prefix_of(run):
    """A service prefix no other set of this machine or array uses: the array job and task ids, else the pid."""
    job = os.environ.get("SLURM_ARRAY_JOB_ID") or os.environ.get("SLURM_JOB_ID")
    task = os.environ.get("SLURM_ARRAY_TASK_ID")
    if job and task and re.fullmatch(r"[0-9]+", job + task):
        return f"s{job}-{task}"[:48]
    return f"b{os.getpid()}-{run.index}"


def command(ctx, run, job, prefix):
    cmd = ["bash", COSIM, "--job", job, "--out", ctx.rel(run.out), "--prefix", prefix, "--no-build"]
    if ctx.debug:
        cmd.append("--debug")
    if run.model_file:
        robot = [os.path.join(ctx.bin, "robot-proc"), "run", "--deadline-s", "5", "--model-file", run.model_file]
        cmd += ["--robot", " ".join(robot)]
    return cmd + ["--", "--quiet", *run.optimiser_args()]


class Running:
    def __init__(self, run, proc, prefix, logfh):
        self.run, self.proc, self.prefix, self.logfh = run, proc, prefix, logfh
        self.t0 = time.monotonic()
        self.stop_sent = None


def start(ctx, run):
    _unlink(ctx.path("status", run.name + ".json"))  # no record of an earlier batch outlives this run's start
    job = prepare(ctx, run)
    prefix = prefix_of(run)
    cmd = command(ctx, run, job, prefix)
    os.makedirs(ctx.path("logs"), exist_ok=True)
    logfh = open(ctx.path("logs", run.name + ".log"), "w", encoding="utf-8")
    logfh.write(f"batch: run {run.index} {run.name}, prefix {prefix}, in {ctx.out}\nbatch: {shlex.join(cmd)}\n")
    logfh.flush()
    env = dict(os.environ, COSIM_BIN_DIR=ctx.bin)
    proc = subprocess.Popen(cmd, cwd=ctx.out, stdin=subprocess.DEVNULL, stdout=logfh, stderr=subprocess.STDOUT,
                            env=env, start_new_session=True)
    return Running(run, proc, prefix, logfh)


def cleanup_prefix(ctx, prefix):
    """What a set killed with -9 leaves: its nodes (robot-proc cleanup), shared memory and launcher lock."""
    subprocess.run([os.path.join(ctx.bin, "robot-proc"), "cleanup", "--prefix", prefix],
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    stem = f"iox2_vm_{prefix}_"
    for top in ("/dev/shm", "/tmp/iceoryx2"):
        for dirpath, dirs, files in os.walk(top):
            for n in dirs + files:
                if n.startswith(stem):
                    p = os.path.join(dirpath, n)
                    shutil.rmtree(p, ignore_errors=True) if os.path.isdir(p) else _unlink(p)
    _unlink(os.path.join(os.environ.get("TMPDIR", "/tmp"), f"cosim-{prefix}.lock"))


def _unlink(p):
    try:
        os.unlink(p)
    except OSError:
        pass


def headline(ctx, run):
    """The summary.json figures of the index: per stage, the cord and accumulated errors, the share below the
    threshold and the cycle time; what became of each stage; the number of co-simulations."""
    try:
        with open(os.path.join(run.out, "summary.json"), encoding="utf-8") as fh:
            s = json.load(fh)
    except (OSError, ValueError):
        return None
    keys = ("cord_error_um", "accumulated_error_mm2", "rms_error_um", "share_below_threshold", "cycle_time_s")
    stages = {k: {f: v.get(f) for f in keys} for k, v in (s.get("stages") or {}).items()}
    return {"co_simulations": s.get("co_simulations"), "statuses": s.get("statuses"), "stages": stages}


def finish(ctx, r, code, forced):
    r.logfh.close()
    if forced:
        cleanup_prefix(ctx, r.prefix)
    wall = time.monotonic() - r.t0
    status = "ok" if code == 0 else ("interrupted" if code == 130 else "failed")
    rec = record(ctx, r.run, status, code, round(wall, 3))
    os.makedirs(ctx.path("status"), exist_ok=True)
    write_json(ctx.path("status", r.run.name + ".json"), rec)
    if code == 0:
        log(f"{r.run.name} ok in {wall:.1f} s")
    else:
        log(f"{r.run.name} {status.upper()} with exit code {code} after {wall:.1f} s "
            f"(log: {ctx.path('logs', r.run.name + '.log')})")
        for line in tail(ctx.path("logs", r.run.name + ".log"), 6):
            print(f"    {line}", file=sys.stderr)
    return rec


def tail(path, n):
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            return [line.rstrip("\n") for line in fh.readlines()[-n:]]
    except OSError:
        return []


def record(ctx, run, status, code, wall):
    rec = {"index": run.index, "name": run.name, "status": status, "exit_code": code, "wall_s": wall,
           "job": os.path.join("jobs", run.name, os.path.basename(run.job)), "out": ctx.rel(run.out),
           "log": os.path.join("logs", run.name + ".log"), "parameters": run.parameters}
    rec["headline"] = headline(ctx, run) if code == 0 else None
    return rec


def write_json(path, obj):
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(obj, fh, indent=2, ensure_ascii=False)
        fh.write("\n")
    os.replace(tmp, path)


def write_index(ctx, runs, recs):
    """batch.json (every run's record, in the batch's order) and batch.csv (one row per run, its last stage)."""
    rows = [recs.get(r.index) or {"index": r.index, "name": r.name, "status": "pending", "exit_code": None,
                                  "wall_s": None, "out": ctx.rel(r.out), "parameters": r.parameters,
                                  "headline": None} for r in runs]
    failed = [r["name"] for r in rows if r["status"] in ("failed", "interrupted")]
    write_json(ctx.path("batch.json"), {"batch": ctx.batch.path, "runs": rows, "failed": failed})
    params = []
    for r in runs:
        params += [k for k in r.parameters if k not in params]
    cols = ["index", "name", "status", "exit_code", "wall_s", "stage", "cord_error_um", "accumulated_error_mm2",
            "share_below_threshold", "cycle_time_s", "co_simulations"]
    with open(ctx.path("batch.csv"), "w", encoding="utf-8") as fh:
        fh.write(",".join(cols + [csv_cell(p) for p in params]) + "\n")
        for r in rows:
            h = r.get("headline") or {}
            stages = h.get("stages") or {}
            last = next((s for s in ("optimised", "compensated", "initial") if s in stages), "")
            m = stages.get(last, {})
            cells = [r["index"], r["name"], r["status"], r["exit_code"], r["wall_s"], last,
                     m.get("cord_error_um"), m.get("accumulated_error_mm2"), m.get("share_below_threshold"),
                     m.get("cycle_time_s"), h.get("co_simulations")]
            cells += [r["parameters"].get(p) for p in params]
            fh.write(",".join(csv_cell(c) for c in cells) + "\n")


def csv_cell(v):
    if v is None:
        return ""
    s = json.dumps(v, ensure_ascii=False) if isinstance(v, (list, dict, bool)) else str(v)
    return '"' + s.replace('"', '""') + '"' if any(c in s for c in ',"\n') else s


def read_records(ctx, runs):
    recs = {}
    for r in runs:
        try:
            with open(ctx.path("status", r.name + ".json"), encoding="utf-8") as fh:
                rec = json.load(fh)
            if rec.get("index") == r.index:
                recs[r.index] = rec
        except (OSError, ValueError):
            pass
    return recs


class Interrupt:
    """SIGINT / SIGTERM raise a flag; the scheduler stops every running set with SIGINT (as a Ctrl-C at the
    terminal would: cosim.sh stops its peers and removes the prefix's shared memory)."""

    def __init__(self):
        self.flag = False
        signal.signal(signal.SIGINT, self.raise_flag)
        signal.signal(signal.SIGTERM, self.raise_flag)

    def raise_flag(self, *_):
        self.flag = True


GRACE_S = 30.0  # after SIGINT, a set still running is killed (SIGKILL) and its prefix cleaned


def schedule(ctx, runs, n, index=True):
    """Run `runs`, at most `n` at once, rewriting the index after each one if `index` (a task writes only its
    record: tasks run at once on a cluster); returns {index: record} and whether the batch was interrupted."""
    stop = Interrupt()
    pending, running, recs = list(runs), [], {}
    while pending or running:
        if stop.flag:
            pending = []
        while pending and len(running) < n and not stop.flag:
            run = pending.pop(0)
            try:
                r = start(ctx, run)
            except (BatchError, OSError) as e:  # its job changed or vanished since the batch was checked
                log(f"{run.name} FAILED before it started: {e}")
                recs[run.index] = record(ctx, run, "failed", 2, 0.0)
                continue
            running.append(r)
            log(f"[{run.index + 1}/{len(ctx.batch.runs)}] {run.name} started (prefix {r.prefix})")
        for r in list(running):
            if stop.flag and r.stop_sent is None:
                r.stop_sent = time.monotonic()
                _signal_group(r.proc, signal.SIGINT)
            forced = r.stop_sent is not None and time.monotonic() - r.stop_sent > GRACE_S
            if forced:
                _signal_group(r.proc, signal.SIGKILL)
                r.proc.wait()
            code = r.proc.poll()
            if code is not None:
                running.remove(r)
                code = 128 - code if code < 0 else code
                recs[r.run.index] = finish(ctx, r, 130 if stop.flag and code != 0 else code, forced)
                if index:
                    write_index(ctx, runs, recs)
        time.sleep(0.05)
    return recs, stop.flag


def _signal_group(proc, sig):
    try:
        os.killpg(proc.pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def slurm_script(ctx, cli, runs):
    q = shlex.quote
    flags = ["--no-build"] + (["--debug"] if ctx.debug else [])
    task = ["scripts/batch.sh", "--task", '"$SLURM_ARRAY_TASK_ID"', "--out", q(ctx.out), *flags, q(ctx.batch.path)]
    lines = [
        "#!/usr/bin/env bash",
        f"# SLURM job array of the batch {ctx.batch.path}: {len(runs)} runs, one per array task (task K = run K",
        "# of `scripts/batch.sh --list`), each one process set of scripts/cosim.sh with its own prefix (array job",
        "# and task ids) and results folder, exactly as the local batch runs it. Written by scripts/batch.sh --slurm.",
        f"# Submit: sbatch {q(os.path.abspath(cli['slurm']))}",
        f"# Then:   scripts/batch.sh --index --out {q(ctx.out)} {q(ctx.batch.path)}   (batch.json, batch.csv)",
        f"#SBATCH --job-name={re.sub(r'[^A-Za-z0-9_.-]', '-', ctx.batch.stem)}",
        f"#SBATCH --array=0-{len(runs) - 1}",
        "#SBATCH --ntasks=1",
        "#SBATCH --cpus-per-task=3",
        f"#SBATCH --output={ctx.path('logs', 'slurm-%A_%a.out')}",
        *[f"#SBATCH {opt}" for opt in cli["sbatch"]],
        "set -u",
    ]
    if os.environ.get("COSIM_BIN_DIR"):
        lines.append(f"export COSIM_BIN_DIR={q(ctx.bin)}")
    lines += [f"cd {q(ROOT)} || exit 1", "exec " + " ".join(task), ""]
    return "\n".join(lines)


def main(argv):
    try:
        cli = parse_cli(argv)
        batch = batch_file.load(cli["batch"], cli["out"])
        ctx = Context(cli, batch)
        runs = batch.runs
        if cli["mode"] == "list":
            for r in runs:
                print(f"{r.index}\t{r.name}\t{os.path.relpath(r.job)}\t{json.dumps(r.parameters)}")
            return 0
        if cli["mode"] == "task" and cli["task"] >= len(runs):
            raise BatchError(f"--task {cli['task']}: the batch {batch.name} has runs 0 to {len(runs) - 1}")
        try:
            os.makedirs(ctx.out, exist_ok=True)
        except OSError as e:
            raise BatchError(f"the batch folder {ctx.out} cannot be created: {e.strerror}") from None
        if cli["mode"] == "index":
            recs = read_records(ctx, runs)
            write_index(ctx, runs, recs)
            done = sum(1 for r in recs.values() if r["status"] == "ok")
            log(f"{ctx.path('batch.json')}: {len(recs)} of {len(runs)} runs recorded, {done} ok")
            return 0 if done == len(runs) else 1
        build(ctx)
        if cli["mode"] == "task":
            runs = [runs[cli["task"]]]
        validate(ctx, runs)
    except BatchError as e:
        print(f"batch.sh: {e}", file=sys.stderr)
        return 2
    if cli["mode"] == "slurm":
        os.makedirs(ctx.path("logs"), exist_ok=True)
        for r in batch.runs:  # the index after the array gathers this array's records only
            _unlink(ctx.path("status", r.name + ".json"))
        with open(cli["slurm"], "w", encoding="utf-8") as fh:
            fh.write(slurm_script(ctx, cli, batch.runs))
        log(f"{cli['slurm']}: array of {len(batch.runs)} tasks; submit it with sbatch {cli['slurm']}")
        return 0
    if cli["mode"] == "task":
        recs, interrupted = schedule(ctx, runs, 1, index=False)
        return 130 if interrupted else recs[runs[0].index]["exit_code"]
    n = cli["jobs"] or len(os.sched_getaffinity(0))
    log(f"{len(runs)} runs in {ctx.out}, up to {n} at once")
    recs, interrupted = schedule(ctx, runs, n)
    write_index(ctx, runs, recs)
    failed = [recs[r.index] for r in runs if r.index in recs and recs[r.index]["exit_code"] != 0]
    for r in failed:
        log(f"run {r['name']}: {r['status']} (exit code {r['exit_code']})")
    ok = sum(1 for r in recs.values() if r["exit_code"] == 0)
    log(f"{ok} of {len(runs)} runs ok; index {ctx.path('batch.json')}")
    if interrupted:
        return 130
    return 1 if failed else 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:]))
    except KeyboardInterrupt:  # before the first run started (while checking the jobs)
        sys.exit(130)
