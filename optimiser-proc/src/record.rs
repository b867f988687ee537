//! Per-step records of a run: the commanded and actual TCP positions with the TCP error e(t) = nominal − actual
//! (position only, as the paper does for linear paths), the milling force and the cutter's engagement flag —
//! and the per-run CSV that writes them. The error indices computed from them are in [`crate::metrics`].
//!
//! A run's records are streamed to disk as the steps arrive ([`RunSink`]: its run CSV and its TCP-state CSV, in
//! the results folder's scratch area [`RunFiles`]); the optimiser keeps in memory only the error samples the
//! metrics, the compensation and the feedrate stage need ([`ErrorSample`], 48 B per step) — so a long program's
//! runs cost disk, not RAM. Files are read back where the whole record is needed ([`read_run_csv`]: the report).

use std::io::{BufRead, BufWriter, Write as _};
use std::path::{Path, PathBuf};

use ipc_types::{Machine, MillingForce, Setpoint, SpindleMode, TcpState};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::metrics::ErrorSample;

/// One step of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    /// Time (s).
    pub t: f64,
    /// Commanded abscissa (m).
    pub s: f64,
    /// Commanded feed (m/s).
    pub feed: f64,
    /// Nominal position (m).
    pub nominal: Vector3<f64>,
    /// Commanded position (m) — differs from nominal once the path is compensated.
    pub commanded: Vector3<f64>,
    /// Actual TCP position (m).
    pub actual: Vector3<f64>,
    /// Milling force on the tool (N).
    pub force: Vector3<f64>,
    /// Engagement flag.
    pub in_cut: bool,
    /// Largest chip thickness (m).
    pub max_chip: f64,
    /// Removed volume this step (m³).
    pub removed_volume: f64,
    /// Spindle torque the cut demands (N·m): τ = −M·z_tcp, the milling moment about the TCP (cutter-proc's
    /// `MillingForce.moment`, the moment of the workpiece on the tool) along the tool axis z_tcp (from the
    /// spindle toward the tip). A right-hand cutter turning clockwise seen from the spindle (M3) spins about
    /// +z_tcp, and the cut resists it: positive while cutting.
    pub spindle_torque: f64,
    /// Spindle power the cut demands (W): τ·Ω with Ω the step's spindle speed (rad/s; 0 with the spindle
    /// stopped).
    pub spindle_power: f64,
}

impl StepRecord {
    /// e = nominal − actual (m).
    pub fn error(&self) -> Vector3<f64> {
        self.nominal - self.actual
    }
}

/// The spindle speed of a step (rad/s): the program's when it commands one, else the job's `job_speed`; 0 with
/// the spindle stopped.
pub fn spindle_speed(m: &Machine, job_speed: f64) -> f64 {
    match m.spindle() {
        SpindleMode::Stopped => 0.0,
        SpindleMode::Clockwise | SpindleMode::CounterClockwise if m.spindle_speed > 0.0 => {
            m.spindle_speed
        }
        _ => job_speed,
    }
}

/// Spindle torque (N·m) and power (W) of a step ([`StepRecord::spindle_torque`]): the moment `f.moment` along
/// the tool axis of the actual TCP pose, at the spindle speed of the step.
pub fn spindle_load(tcp: &TcpState, f: &MillingForce, job_speed: f64) -> (f64, f64) {
    let [x, y, z, w] = tcp.orientation;
    let q = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
    let axis = q * Vector3::z();
    let torque = -Vector3::from(f.moment).dot(&axis);
    (torque, torque * spindle_speed(&tcp.machine, job_speed))
}

/// Column names of the per-run CSV (SI; the unit ends each name).
pub const RUN_COLUMNS: &str = "t_s,s_m,feed_m_s,nominal_x_m,nominal_y_m,nominal_z_m,commanded_x_m,commanded_y_m,\
     commanded_z_m,actual_x_m,actual_y_m,actual_z_m,error_x_m,error_y_m,error_z_m,error_norm_m,force_x_n,force_y_n,\
     force_z_n,in_cut,max_chip_m,removed_volume_m3,spindle_torque_nm,spindle_power_w";

/// The per-run CSV text (SI units; shortest round-trip float format, so equal runs give equal bytes).
pub fn run_csv(recs: &[StepRecord]) -> String {
    run_csv_every(recs, 1)
}

/// Whether step `i` of `steps` goes into a run CSV decimated by `every` ([`run_csv_every`]).
fn kept(in_cut: bool, i: usize, steps: usize, every: usize) -> bool {
    in_cut || i.is_multiple_of(every.max(1)) || i + 1 == steps
}

/// Append the CSV row of `r` (with its newline) to `s`.
fn push_row(s: &mut String, r: &StepRecord) {
    let e = r.error();
    let v = [
        r.t,
        r.s,
        r.feed,
        r.nominal.x,
        r.nominal.y,
        r.nominal.z,
        r.commanded.x,
        r.commanded.y,
        r.commanded.z,
        r.actual.x,
        r.actual.y,
        r.actual.z,
        e.x,
        e.y,
        e.z,
        e.norm(),
        r.force.x,
        r.force.y,
        r.force.z,
        // (1 and 0 are written as integers)
        f64::from(u8::from(r.in_cut)),
        r.max_chip,
        r.removed_volume,
        r.spindle_torque,
        r.spindle_power,
    ];
    ipc_types::csv::push_values(s, v);
    s.push('\n');
}

/// [`run_csv`] decimated for long runs: every step where the tool cuts, every `every`-th step elsewhere, and the
/// last step (`every` = 1: every step).
pub fn run_csv_every(recs: &[StepRecord], every: usize) -> String {
    let mut s = String::with_capacity(recs.len() / every.max(1) * 300);
    s.push_str(RUN_COLUMNS);
    s.push('\n');
    for (i, r) in recs.iter().enumerate() {
        if kept(r.in_cut, i, recs.len(), every) {
            push_row(&mut s, r);
        }
    }
    s
}

/// The record of one step from its setpoint, nominal position, TCP state and milling force; `job_speed` is the
/// job's spindle speed (rad/s).
pub fn record(
    sp: &Setpoint,
    nominal: &Vector3<f64>,
    tcp: &TcpState,
    f: &MillingForce,
    job_speed: f64,
) -> StepRecord {
    let (spindle_torque, spindle_power) = spindle_load(tcp, f, job_speed);
    StepRecord {
        t: sp.header.time,
        s: sp.s,
        feed: sp.feed,
        nominal: *nominal,
        commanded: Vector3::from(sp.position),
        actual: Vector3::from(tcp.position),
        force: Vector3::from(f.force),
        in_cut: f.in_cut != 0,
        max_chip: f.max_chip_thickness,
        removed_volume: f.removed_volume,
        spindle_torque,
        spindle_power,
    }
}

/// The files of one run in the results folder's scratch area: its run CSV and its TCP-state CSV. They are
/// removed when the last [`RunFiles`] handle goes (a run nobody keeps leaves nothing); a stage keeps a run by
/// linking its CSV under a name of the results folder ([`RunFiles::keep_as`]).
#[derive(Debug)]
pub struct RunFiles {
    /// The run CSV ([`RUN_COLUMNS`]), decimated as the run was recorded.
    pub run_csv: PathBuf,
    /// The TCP state of every step (`ipc_types::csv` TCP columns).
    pub tcp_csv: PathBuf,
}

impl RunFiles {
    /// The files of run `id` in `dir`.
    pub fn new(dir: &Path, id: u64) -> Self {
        Self {
            run_csv: dir.join(format!("run-{id}.csv")),
            tcp_csv: dir.join(format!("tcp-{id}.csv")),
        }
    }

    /// Make `from` (one of this run's files) also `to`: a hard link, or a copy where the file system has none.
    pub fn keep_as(from: &Path, to: &Path) -> std::io::Result<()> {
        let _ = std::fs::remove_file(to);
        std::fs::hard_link(from, to).or_else(|_| std::fs::copy(from, to).map(|_| ()))
    }
}

impl Drop for RunFiles {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.run_csv);
        let _ = std::fs::remove_file(&self.tcp_csv);
        // The scratch folder goes with its last run (removing a folder that is not empty fails).
        if let Some(d) = self.run_csv.parent() {
            let _ = std::fs::remove_dir(d);
        }
    }
}

/// A run's records streamed to its [`RunFiles`] step by step: the run CSV (every cutting step and every
/// `every`-th step elsewhere), every TCP state, and in memory the error samples only. A write failure is kept
/// and reported by [`RunSink::finish`]: the co-simulation itself runs to its end.
pub struct RunSink {
    run: BufWriter<std::fs::File>,
    tcp: BufWriter<std::fs::File>,
    files: RunFiles,
    steps: usize,
    every: usize,
    job_speed: f64,
    samples: Vec<ErrorSample>,
    line: String,
    failed: Option<(PathBuf, std::io::Error)>,
}

impl RunSink {
    /// A sink for a run of `steps` steps into `files` (their folder is created).
    pub fn create(
        files: RunFiles,
        steps: usize,
        every: usize,
        job_speed: f64,
    ) -> Result<Self, (PathBuf, std::io::Error)> {
        let mut sink = Self::open(files, steps, steps, every, job_speed, |p| {
            if let Some(d) = p.parent() {
                std::fs::create_dir_all(d)?;
            }
            std::fs::File::create(p)
        })?;
        let head = writeln!(sink.run, "{RUN_COLUMNS}");
        head.map_err(|e| (sink.files.run_csv.clone(), e))?;
        let head = writeln!(sink.tcp, "{}", ipc_types::csv::TCP_COLUMNS);
        head.map_err(|e| (sink.files.tcp_csv.clone(), e))?;
        Ok(sink)
    }

    /// Continue a run of `steps` steps that was stopped (its sink finished, `files` with its records so far):
    /// the next steps are appended to the same files as if the sink had never been finished; its samples are
    /// those of the next steps only (room for `rest` of them).
    pub fn resume(
        files: RunFiles,
        rest: usize,
        steps: usize,
        every: usize,
        job_speed: f64,
    ) -> Result<Self, (PathBuf, std::io::Error)> {
        Self::open(files, rest, steps, every, job_speed, |p| {
            std::fs::OpenOptions::new().append(true).open(p)
        })
    }

    /// The sink over the two files of `files` opened by `open`, with room for `room` samples.
    fn open(
        files: RunFiles,
        room: usize,
        steps: usize,
        every: usize,
        job_speed: f64,
        open: impl Fn(&Path) -> std::io::Result<std::fs::File>,
    ) -> Result<Self, (PathBuf, std::io::Error)> {
        let writer = |p: &Path| -> Result<BufWriter<std::fs::File>, (PathBuf, std::io::Error)> {
            let f = open(p).map_err(|e| (p.to_path_buf(), e))?;
            Ok(BufWriter::with_capacity(1 << 16, f))
        };
        let run = writer(&files.run_csv)?;
        let tcp = writer(&files.tcp_csv)?;
        Ok(Self {
            run,
            tcp,
            files,
            steps,
            every: every.max(1),
            job_speed,
            samples: Vec::with_capacity(room),
            line: String::with_capacity(512),
            failed: None,
        })
    }

    /// Take steps 0..c from a reference run of `ref_steps` steps with the same setpoints up to c (the start of
    /// a run resumed from a checkpoint at step c): its error samples, and the rows of its run CSV and TCP CSV
    /// for those steps.
    pub fn prefill(
        &mut self,
        samples: &[ErrorSample],
        files: &RunFiles,
        c: usize,
        ref_steps: usize,
    ) -> Result<(), (PathBuf, std::io::Error)> {
        self.samples.extend_from_slice(&samples[..c]);
        let rows = (0..c)
            .filter(|&i| kept(samples[i].in_cut, i, ref_steps, self.every))
            .count();
        copy_rows(&files.run_csv, rows, &mut self.run)?;
        copy_rows(&files.tcp_csv, c, &mut self.tcp)
    }

    /// End the run with the steps `j0`.. of a reference run of `ref_steps` steps that it has rejoined
    /// (`workflow::resim::Join`), shifted by `shift` in time: their error samples, the reference's run-CSV rows
    /// of those steps and its TCP rows, renumbered from the run's next step.
    pub fn splice(
        &mut self,
        samples: &[ErrorSample],
        files: &RunFiles,
        j0: usize,
        shift: f64,
    ) -> Result<(), (PathBuf, std::io::Error)> {
        let ref_steps = samples.len();
        let next = self.samples.len();
        self.samples
            .extend(samples[j0..].iter().map(|x| ErrorSample {
                t: x.t + shift,
                ..*x
            }));
        let skip = (0..j0)
            .filter(|&i| kept(samples[i].in_cut, i, ref_steps, self.every))
            .count();
        let shifted = |l: &str, fields: usize| -> String {
            let mut parts: Vec<String> = l.split(',').map(str::to_string).collect();
            if let Some(t) = parts.get(fields).and_then(|x| x.parse::<f64>().ok()) {
                parts[fields] = (t + shift).to_string();
            }
            parts.join(",")
        };
        copy_rows_from(&files.run_csv, skip, &mut self.run, |_, l| shifted(l, 0))?;
        copy_rows_from(&files.tcp_csv, j0, &mut self.tcp, |k, l| {
            let row = shifted(l, 1);
            let rest = row.split_once(',').map_or("", |(_, r)| r);
            format!("{},{rest}", next + k)
        })
    }

    /// The error samples of the steps so far.
    pub fn samples(&self) -> &[ErrorSample] {
        &self.samples
    }

    /// Record step `n`.
    pub fn step(
        &mut self,
        n: usize,
        sp: &Setpoint,
        nominal: &Vector3<f64>,
        tcp: &TcpState,
        f: &MillingForce,
    ) {
        let r = record(sp, nominal, tcp, f, self.job_speed);
        self.samples.push(ErrorSample {
            t: r.t,
            s: r.s,
            error: r.error(),
            in_cut: r.in_cut,
        });
        if self.failed.is_some() {
            return;
        }
        self.line.clear();
        if kept(r.in_cut, n, self.steps, self.every) {
            push_row(&mut self.line, &r);
            if let Err(e) = self.run.write_all(self.line.as_bytes()) {
                self.failed = Some((self.files.run_csv.clone(), e));
                return;
            }
        }
        let written = ipc_types::csv::write_line(&mut self.tcp, &mut self.line, |l| {
            ipc_types::csv::push_tcp_row(l, tcp)
        });
        if let Err(e) = written {
            self.failed = Some((self.files.tcp_csv.clone(), e));
        }
    }

    /// Flush the files: the error samples of every step and the run's files, or the first write failure.
    pub fn finish(mut self) -> Result<(Vec<ErrorSample>, RunFiles), (PathBuf, std::io::Error)> {
        if let Some(f) = self.failed.take() {
            return Err(f);
        }
        self.run
            .flush()
            .map_err(|e| (self.files.run_csv.clone(), e))?;
        self.tcp
            .flush()
            .map_err(|e| (self.files.tcp_csv.clone(), e))?;
        let samples = std::mem::take(&mut self.samples);
        let RunSink { files, .. } = self;
        Ok((samples, files))
    }
}

/// Copy the first `rows` rows after the header of the CSV `from` to `to`.
fn copy_rows(
    from: &Path,
    rows: usize,
    to: &mut impl std::io::Write,
) -> Result<(), (PathBuf, std::io::Error)> {
    let err = |e| (from.to_path_buf(), e);
    let f = std::fs::File::open(from).map_err(err)?;
    let mut lines = std::io::BufReader::new(f).lines().skip(1);
    for _ in 0..rows {
        let l = lines.next().ok_or_else(|| {
            err(std::io::Error::new(
                std::io::ErrorKind::UnexpectedEof,
                format!("fewer than {rows} rows"),
            ))
        })?;
        let l = l.map_err(err)?;
        writeln!(to, "{l}").map_err(err)?;
    }
    Ok(())
}

/// Copy the rows after the first `skip` rows after the header of the CSV `from` to `to`, each as `map(k, row)`
/// with k its index among the copied rows.
fn copy_rows_from(
    from: &Path,
    skip: usize,
    to: &mut impl std::io::Write,
    map: impl Fn(usize, &str) -> String,
) -> Result<(), (PathBuf, std::io::Error)> {
    let err = |e| (from.to_path_buf(), e);
    let f = std::fs::File::open(from).map_err(err)?;
    for (k, l) in std::io::BufReader::new(f)
        .lines()
        .skip(1 + skip)
        .enumerate()
    {
        let l = l.map_err(err)?;
        writeln!(to, "{}", map(k, &l)).map_err(err)?;
    }
    Ok(())
}

/// Walk the rows of a run CSV ([`RUN_COLUMNS`]): every `k`-th row with k = ⌈rows / max_rows⌉ (all of them
/// when `max_rows` ≥ the row count) and the last row, each passed to `row` with its line number; returns the
/// number of rows passed. Errors name the file and line.
fn walk_run_csv(
    path: &Path,
    max_rows: usize,
    mut row: impl FnMut(usize, &str) -> Result<(), String>,
) -> Result<usize, String> {
    use std::io::BufRead as _;
    let io = |e: std::io::Error| format!("{}: {e}", path.display());
    let open = || {
        std::fs::File::open(path)
            .map(|f| std::io::BufReader::with_capacity(1 << 16, f))
            .map_err(io)
    };
    let rows = count_lines(&mut open()?).map_err(io)?.saturating_sub(1);
    let k = rows.div_ceil(max_rows.max(1)).max(1);
    let mut r = open()?;
    // (One buffer for every line; a line skipped is not checked as UTF-8.)
    let mut buf = Vec::with_capacity(1024);
    const NOT_UTF8: &str = "stream did not contain valid UTF-8";
    let head = match r.read_until(b'\n', &mut buf).map_err(io)? {
        0 => None,
        _ => Some(line_text(&buf).ok_or_else(|| format!("{}: {NOT_UTF8}", path.display()))?),
    };
    if head.map(str::trim) != Some(RUN_COLUMNS) {
        return Err(format!(
            "{}:1: expected the run CSV header {RUN_COLUMNS:?}",
            path.display()
        ));
    }
    let mut n = 0;
    for i in 0usize.. {
        buf.clear();
        let got = r
            .read_until(b'\n', &mut buf)
            .map_err(|e| format!("{}:{}: {e}", path.display(), i + 2))?;
        if got == 0 {
            break;
        }
        if !(i.is_multiple_of(k) || i + 1 == rows) {
            continue;
        }
        let l =
            line_text(&buf).ok_or_else(|| format!("{}:{}: {NOT_UTF8}", path.display(), i + 2))?;
        row(i + 2, l)?;
        n += 1;
    }
    Ok(n)
}

/// A line read with its end (`\n`, `\r\n`) as text without it, as `BufRead::lines` gives it; `None` when
/// it is not UTF-8.
fn line_text(buf: &[u8]) -> Option<&str> {
    let l = match buf.strip_suffix(b"\n") {
        Some(l) => l.strip_suffix(b"\r").unwrap_or(l),
        None => buf,
    };
    std::str::from_utf8(l).ok()
}

/// Call `f(j, field)` for each comma-separated field of `l`, in order; returns the number of fields. (One
/// pass over the bytes: a run CSV row has 24 short fields.)
fn for_each_field<'a>(l: &'a str, mut f: impl FnMut(usize, &'a str)) -> usize {
    let (mut start, mut j) = (0, 0);
    for (i, &c) in l.as_bytes().iter().enumerate() {
        if c == b',' {
            f(j, &l[start..i]);
            j += 1;
            start = i + 1;
        }
    }
    f(j, &l[start..]);
    j + 1
}

/// The number of lines of `r` as `BufRead::lines` counts them (a last line without its newline counts).
fn count_lines(r: &mut impl std::io::BufRead) -> std::io::Result<usize> {
    let (mut n, mut last) = (0, b'\n');
    loop {
        let buf = r.fill_buf()?;
        let Some(&b) = buf.last() else { break };
        n += buf.iter().filter(|&&c| c == b'\n').count();
        last = b;
        let len = buf.len();
        r.consume(len);
    }
    Ok(n + usize::from(last != b'\n'))
}

/// Read a run CSV back ([`RUN_COLUMNS`]): every `k`-th row with k = ⌈rows / max_rows⌉ (all of them when
/// `max_rows` ≥ the row count), and the last row. Errors name the file and line.
pub fn read_run_csv(path: &Path, max_rows: usize) -> Result<Vec<StepRecord>, String> {
    const N: usize = 24;
    debug_assert_eq!(RUN_COLUMNS.split(',').count(), N);
    let mut out = Vec::new();
    walk_run_csv(path, max_rows, |line, l| {
        let mut v = [0.0; N];
        let mut bad = None;
        let n = for_each_field(l, |j, x| match x.trim().parse::<f64>() {
            Ok(x) if j < N => v[j] = x,
            Ok(_) => {}
            Err(e) => {
                bad.get_or_insert(e);
            }
        });
        if let Some(e) = bad {
            return Err(format!("{}:{line}: {e}", path.display()));
        }
        if n != N {
            return Err(format!(
                "{}:{line}: {n} fields, expected {N}",
                path.display()
            ));
        }
        let v3 = |j: usize| Vector3::new(v[j], v[j + 1], v[j + 2]);
        out.push(StepRecord {
            t: v[0],
            s: v[1],
            feed: v[2],
            nominal: v3(3),
            commanded: v3(6),
            actual: v3(9),
            force: v3(16),
            in_cut: v[19] != 0.0,
            max_chip: v[20],
            removed_volume: v[21],
            spindle_torque: v[22],
            spindle_power: v[23],
        });
        Ok(())
    })?;
    Ok(out)
}

/// The columns `names` ([`RUN_COLUMNS`] names) of a run CSV, rows taken as [`read_run_csv`] takes them: one
/// vector per name. Only those fields are parsed (the figures' read-back); the row's field count is checked.
pub fn read_run_columns(
    path: &Path,
    names: &[&str],
    max_rows: usize,
) -> Result<Vec<Vec<f64>>, String> {
    let all: Vec<&str> = RUN_COLUMNS.split(',').collect();
    let mut idx = Vec::with_capacity(names.len());
    for n in names {
        match all.iter().position(|c| c == n) {
            Some(i) => idx.push(i),
            None => return Err(format!("{}: no run CSV column {n:?}", path.display())),
        }
    }
    let mut out = vec![Vec::new(); names.len()];
    walk_run_csv(path, max_rows, |line, l| {
        // (Only the fields asked for are parsed; the first that does not read is reported after the count.)
        let mut bad = None;
        let n = for_each_field(l, |j, f| {
            for (o, _) in out.iter_mut().zip(&idx).filter(|(_, &i)| i == j) {
                match f.trim().parse::<f64>() {
                    Ok(v) => o.push(v),
                    Err(e) => {
                        bad.get_or_insert(e);
                    }
                }
            }
        });
        if n != all.len() {
            return Err(format!(
                "{}:{line}: {n} fields, expected {}",
                path.display(),
                all.len()
            ));
        }
        match bad {
            Some(e) => Err(format!("{}:{line}: {e}", path.display())),
            None => Ok(()),
        }
    })?;
    Ok(out)
}

/// Write a file, creating its folder.
pub fn write_file(path: &Path, text: &str) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(path, text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn recs(n: usize) -> Vec<StepRecord> {
        (0..n)
            .map(|i| {
                let x = i as f64;
                StepRecord {
                    t: x * 1e-4,
                    s: x * 3.7e-6,
                    feed: 0.0375,
                    nominal: Vector3::new(1.45 + x * 1e-6, -0.02, 0.304),
                    commanded: Vector3::new(1.45 + x * 1e-6, -0.02 + 1e-5, 0.304),
                    actual: Vector3::new(1.45 + x * 1.1e-6, -0.02 - 3e-5 * (x * 0.3).sin(), 0.3041),
                    force: Vector3::new(10.0 * x.cos(), -42.5, 3.25e-3 * x),
                    in_cut: i % 3 != 0,
                    max_chip: 1e-4 * (x * 0.1).sin().abs(),
                    removed_volume: 2.5e-12 * x,
                    spindle_torque: 0.8 * x.sin(),
                    spindle_power: 940.0 * x.sin(),
                }
            })
            .collect()
    }

    fn file(name: &str, text: &str) -> PathBuf {
        let p = std::env::temp_dir().join(format!("run-csv-{name}-{}.csv", std::process::id()));
        std::fs::write(&p, text).unwrap();
        p
    }

    /// The read-back: every row or every k-th and the last, the same numbers as written, with CRLF line ends or
    /// no newline at the end as well; only the columns asked for; errors at their file and line.
    #[test]
    fn run_csv_reads_back_what_was_written() {
        let r = recs(10);
        let text = run_csv(&r);
        let p = file("lf", &text);
        assert_eq!(read_run_csv(&p, usize::MAX).unwrap(), r);
        // max_rows 3 of 10: every 4th row (0, 4, 8) and the last.
        let some = read_run_csv(&p, 3).unwrap();
        assert_eq!(some, [r[0], r[4], r[8], r[9]]);
        let cols = read_run_columns(&p, &["spindle_power_w", "t_s"], usize::MAX).unwrap();
        assert_eq!(
            cols[0],
            r.iter().map(|x| x.spindle_power).collect::<Vec<_>>()
        );
        assert_eq!(cols[1], r.iter().map(|x| x.t).collect::<Vec<_>>());
        let crlf = file("crlf", text.replace('\n', "\r\n").trim_end());
        assert_eq!(read_run_csv(&crlf, usize::MAX).unwrap(), r);
        assert_eq!(read_run_csv(&crlf, 3).unwrap(), some);
        // A field that does not read, a row short of fields, a wrong header.
        let mut rows: Vec<String> = text.lines().map(String::from).collect();
        rows[4] = rows[4].replacen(',', ",x", 1);
        let bad = file("bad", &rows.join("\n"));
        let e = read_run_csv(&bad, usize::MAX).unwrap_err();
        assert!(
            e.ends_with(&format!("{}:5: invalid float literal", bad.display())),
            "{e}"
        );
        // (Only the columns asked for are parsed.)
        assert_eq!(
            read_run_columns(&bad, &["t_s"], usize::MAX).unwrap()[0],
            cols[1]
        );
        let e = read_run_columns(&bad, &["s_m"], usize::MAX).unwrap_err();
        assert!(e.contains(":5: invalid float literal"), "{e}");
        rows[4] = rows[4].replacen(",x", ",,", 1);
        let extra = file("extra", &rows.join("\n"));
        let e = read_run_columns(&extra, &["t_s"], usize::MAX).unwrap_err();
        assert!(
            e.contains("extra") && e.contains(":5: 25 fields, expected 24"),
            "{e}"
        );
        let mut cut: Vec<&str> = text.lines().collect();
        cut[3] = cut[3].rsplit_once(',').unwrap().0;
        let short = file("short", &cut.join("\n"));
        assert!(read_run_csv(&short, usize::MAX)
            .unwrap_err()
            .contains("fields, expected 24"));
        let head = file("head", &text[1..]);
        assert!(read_run_csv(&head, usize::MAX)
            .unwrap_err()
            .contains(":1: expected the run CSV header"));
        for f in [p, crlf, bad, extra, short, head] {
            let _ = std::fs::remove_file(f);
        }
        for (t, n) in [
            ("", 0),
            ("a", 1),
            ("a\n", 1),
            ("a\nb", 2),
            ("a\r\nb\r\n", 2),
        ] {
            assert_eq!(count_lines(&mut t.as_bytes()).unwrap(), n, "{t:?}");
        }
    }
}
