//! The messages in file form: one CSV row per message, so that robot-proc and cutter-proc can run on their
//! own from files (`standalone`) and files can be compared across runs. Columns are SI, world frame.
//! Floating-point values are written in Rust's shortest round-trip form (`Display`, written by
//! [`crate::float_text`]), so reading back is exact.
//!
//! Setpoint and TCP-state rows end with the step's [`Machine`] state — `tool` (T number, 0 = the job's
//! `[tool]`), `spindle` ([`SpindleMode`] code: 0 the job's, 1 M3, 2 M4, 3 M5) and `spindle_speed_rad_s`
//! (0 = the job's) — so that a standalone cutter cuts each step with the program's tool and spindle. Files
//! written before those columns existed ([`LEGACY_SETPOINT_COLUMNS`], [`LEGACY_TCP_COLUMNS`]) are still read,
//! every step with the job's tool and spindle, and so are files from before the units were written into the
//! column names (`t`, `x`, `fx`… instead of `t_s`, `x_m`, `fx_n`…; same values).

use crate::messages::{Header, Machine, MillingForce, Setpoint, SpindleMode, TcpState};
use crate::names::Role;

/// A CSV row could not be decoded.
#[derive(Debug, thiserror::Error)]
#[error("{file}:{line}: {message}")]
pub struct CsvError {
    pub file: String,
    pub line: usize,
    pub message: String,
}

macro_rules! setpoint_motion_columns {
    () => {
        "step,t_s,s_m,feed_m_s,x_m,y_m,z_m,qx,qy,qz,qw,vx_m_s,vy_m_s,vz_m_s,wx_rad_s,wy_rad_s,wz_rad_s,\
         ax_m_s2,ay_m_s2,az_m_s2,alx_rad_s2,aly_rad_s2,alz_rad_s2"
    };
}
macro_rules! tcp_motion_columns {
    () => {
        "step,t_s,x_m,y_m,z_m,qx,qy,qz,qw,vx_m_s,vy_m_s,vz_m_s,wx_rad_s,wy_rad_s,wz_rad_s"
    };
}
macro_rules! machine_columns {
    () => {
        "tool,spindle,spindle_speed_rad_s"
    };
}
/// The machine-state columns that end a setpoint or TCP-state row (module doc).
pub const MACHINE_COLUMNS: &str = machine_columns!();
/// Column names of a setpoint file (the unit ends each name: `_m`, `_m_s`, `_rad_s2`…; quaternions unitless).
pub const SETPOINT_COLUMNS: &str = concat!(setpoint_motion_columns!(), ",", machine_columns!());
/// Column names of a TCP-state (pose) file.
pub const TCP_COLUMNS: &str = concat!(tcp_motion_columns!(), ",", machine_columns!());
/// Column names of a milling-force file.
pub const FORCE_COLUMNS: &str =
    "step,t_s,fx_n,fy_n,fz_n,mx_nm,my_nm,mz_nm,in_cut,max_chip_m,removed_volume_m3";
/// Setpoint columns of files written before the machine columns (and before units in the names): read as the
/// job's tool and spindle.
pub const LEGACY_SETPOINT_COLUMNS: &str =
    "step,t,s,feed,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz,ax,ay,az,alx,aly,alz";
/// TCP-state columns of files written before the machine columns: read as the job's tool and spindle.
pub const LEGACY_TCP_COLUMNS: &str = "step,t,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz";
/// Setpoint columns of files written with the machine columns but before units in the names (same values).
const UNITLESS_SETPOINT_COLUMNS: &str =
    "step,t,s,feed,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz,ax,ay,az,alx,aly,alz,tool,spindle,spindle_speed";
/// TCP-state columns with the machine columns but before units in the names.
const UNITLESS_TCP_COLUMNS: &str =
    "step,t,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz,tool,spindle,spindle_speed";
/// Force columns before units in the names.
const UNITLESS_FORCE_COLUMNS: &str = "step,t,fx,fy,fz,mx,my,mz,in_cut,max_chip,removed_volume";

/// Append `vals` to `s`, comma-separated ([`crate::float_text`]).
pub fn push_values(s: &mut String, vals: impl IntoIterator<Item = f64>) {
    for (i, v) in vals.into_iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        crate::float_text::push_f64(s, v);
    }
}

/// Append `step` and `vals`, comma-separated, to `s`.
fn push_joined(s: &mut String, step: u64, vals: impl IntoIterator<Item = f64>) {
    use std::fmt::Write;
    let _ = write!(s, "{step},");
    push_values(s, vals);
}

/// Write one line to `w`: `line` cleared, filled by `fill`, ended by a newline (a buffer reused from row to
/// row).
pub fn write_line(
    w: &mut impl std::io::Write,
    line: &mut String,
    fill: impl FnOnce(&mut String),
) -> std::io::Result<()> {
    line.clear();
    fill(line);
    line.push('\n');
    w.write_all(line.as_bytes())
}

/// The machine columns of a row (tool and spindle code are whole numbers, exact in f64).
fn machine_values(m: &Machine) -> [f64; 3] {
    [f64::from(m.tool), f64::from(m.spindle), m.spindle_speed]
}

/// Append the CSV row of one setpoint (no newline) to `s`.
pub fn push_setpoint_row(s: &mut String, m: &Setpoint) {
    let v = [m.header.time, m.s, m.feed]
        .into_iter()
        .chain(m.position)
        .chain(m.orientation)
        .chain(m.linear_velocity)
        .chain(m.angular_velocity)
        .chain(m.linear_acceleration)
        .chain(m.angular_acceleration)
        .chain(machine_values(&m.machine));
    push_joined(s, m.header.step, v);
}

/// One setpoint as a CSV row.
pub fn setpoint_row(m: &Setpoint) -> String {
    let mut s = String::with_capacity(512);
    push_setpoint_row(&mut s, m);
    s
}

/// Append the CSV row of one TCP state (no newline) to `s`.
pub fn push_tcp_row(s: &mut String, m: &TcpState) {
    let v = [m.header.time]
        .into_iter()
        .chain(m.position)
        .chain(m.orientation)
        .chain(m.linear_velocity)
        .chain(m.angular_velocity)
        .chain(machine_values(&m.machine));
    push_joined(s, m.header.step, v);
}

/// One TCP state as a CSV row.
pub fn tcp_row(m: &TcpState) -> String {
    let mut s = String::with_capacity(384);
    push_tcp_row(&mut s, m);
    s
}

/// Append the CSV row of one milling force (no newline) to `s`.
pub fn push_force_row(s: &mut String, m: &MillingForce) {
    let v = [m.header.time]
        .into_iter()
        .chain(m.force)
        .chain(m.moment)
        .chain([m.in_cut as f64, m.max_chip_thickness, m.removed_volume]);
    push_joined(s, m.header.step, v);
}

/// One milling force as a CSV row.
pub fn force_row(m: &MillingForce) -> String {
    let mut s = String::with_capacity(256);
    push_force_row(&mut s, m);
    s
}

fn csv_error(file: &str, line: usize, message: String) -> CsvError {
    CsvError {
        file: file.to_string(),
        line,
        message,
    }
}

/// The columns of a CSV file whose header line is one of `accepted` (the current header first, then those of
/// earlier file formats with the same values, each with whether it has the machine columns): the matched
/// columns and whether the machine columns are there.
fn header<'a>(
    file: &str,
    head: Option<&str>,
    accepted: &[(&'a str, bool)],
) -> Result<(&'a str, bool), CsvError> {
    let Some(head) = head else {
        return Err(csv_error(file, 1, "empty file".into()));
    };
    if let Some(&(columns, with_machine)) = accepted.iter().find(|(c, _)| head.trim() == *c) {
        return Ok((columns, with_machine));
    }
    let older: Vec<String> = accepted[1..]
        .iter()
        .map(|(c, _)| format!("{c:?}"))
        .collect();
    let or = match older.is_empty() {
        true => String::new(),
        false => format!(" (or, from an earlier version, {})", older.join(" or ")),
    };
    Err(csv_error(
        file,
        1,
        format!(
            "expected header {:?}{or}, found {:?}",
            accepted[0].0,
            head.trim()
        ),
    ))
}

/// One numeric row `l` (line number `line`) of a file with `columns`: its step and values; `None` for a blank
/// line.
fn row(
    file: &str,
    columns: &str,
    line: usize,
    l: &str,
) -> Result<Option<(u64, Vec<f64>)>, CsvError> {
    let err = |message: String| csv_error(file, line, message);
    if l.trim().is_empty() {
        return Ok(None);
    }
    let n = columns.split(',').count();
    let fields: Vec<&str> = l.split(',').map(str::trim).collect();
    if fields.len() != n {
        return Err(err(format!("{} fields, expected {n}", fields.len())));
    }
    let step: u64 = fields[0]
        .parse()
        .map_err(|_| err(format!("step {:?} is not an integer", fields[0])))?;
    let mut vals = Vec::with_capacity(n - 1);
    for (k, f) in fields[1..].iter().enumerate() {
        let v: f64 = f.parse().map_err(|_| {
            let col = columns.split(',').nth(k + 1).unwrap_or("?");
            err(format!("column {col}: {f:?} is not a number"))
        })?;
        if !v.is_finite() {
            let col = columns.split(',').nth(k + 1).unwrap_or("?");
            return Err(err(format!("column {col}: {f} is not finite")));
        }
        vals.push(v);
    }
    Ok(Some((step, vals)))
}

/// Read the numeric rows of a CSV file whose header line is one of `accepted` ([`header`]). Gives whether the
/// machine columns are there, and the rows (line, step, values).
#[allow(clippy::type_complexity)]
fn rows(
    file: &str,
    text: &str,
    accepted: &[(&str, bool)],
) -> Result<(bool, Vec<(usize, u64, Vec<f64>)>), CsvError> {
    let mut lines = text.lines().enumerate();
    let (columns, with_machine) = header(file, lines.next().map(|(_, h)| h), accepted)?;
    let mut out = Vec::new();
    for (i, l) in lines {
        if let Some((step, vals)) = row(file, columns, i + 1, l)? {
            out.push((i + 1, step, vals));
        }
    }
    Ok((with_machine, out))
}

/// The machine state of a row's last three values (`tool, spindle, spindle_speed`), range-checked.
fn machine_of(file: &str, line: usize, v: &[f64]) -> Result<Machine, CsvError> {
    let err = |message: String| csv_error(file, line, message);
    let [tool, spindle, speed] = [v[0], v[1], v[2]];
    if !(tool >= 0.0 && tool.fract() == 0.0 && tool <= f64::from(u32::MAX)) {
        return Err(err(format!(
            "column tool: {tool} is not a tool number (a whole number >= 0; 0 = the job's [tool])"
        )));
    }
    let modes = [
        SpindleMode::JobDefault,
        SpindleMode::Clockwise,
        SpindleMode::CounterClockwise,
        SpindleMode::Stopped,
    ];
    let Some(mode) = modes.iter().find(|m| **m as u32 as f64 == spindle) else {
        return Err(err(format!(
            "column spindle: {spindle} is not a spindle mode (0 the job's, 1 M3, 2 M4, 3 M5)"
        )));
    };
    if speed < 0.0 {
        return Err(err(format!(
            "column spindle_speed_rad_s: {speed} rad/s is negative (0 = the job's speed)"
        )));
    }
    Ok(Machine {
        tool: tool as u32,
        spindle: *mode as u32,
        spindle_speed: speed,
    })
}

/// The machine state of a row: its last three values when the file has the machine columns, else the job's.
fn row_machine(
    file: &str,
    with_machine: bool,
    line: usize,
    v: &[f64],
) -> Result<Machine, CsvError> {
    match with_machine {
        true => machine_of(file, line, &v[v.len() - 3..]),
        false => Ok(Machine::default()),
    }
}

fn a3(v: &[f64]) -> [f64; 3] {
    [v[0], v[1], v[2]]
}

/// Parse a setpoint file ([`SETPOINT_COLUMNS`], or [`LEGACY_SETPOINT_COLUMNS`]: the job's tool and spindle).
pub fn read_setpoints(file: &str, text: &str) -> Result<Vec<Setpoint>, CsvError> {
    let (with_machine, r) = rows(file, text, SETPOINT_HEADERS)?;
    r.into_iter()
        .map(|(line, step, v)| setpoint_of(file, with_machine, line, step, &v))
        .collect()
}

/// The headers a setpoint file may have (current first), each with whether it has the machine columns.
const SETPOINT_HEADERS: &[(&str, bool)] = &[
    (SETPOINT_COLUMNS, true),
    (UNITLESS_SETPOINT_COLUMNS, true),
    (LEGACY_SETPOINT_COLUMNS, false),
];

fn setpoint_of(
    file: &str,
    with_machine: bool,
    line: usize,
    step: u64,
    v: &[f64],
) -> Result<Setpoint, CsvError> {
    Ok(Setpoint {
        header: Header::new(Role::Optimiser, 0, step, v[0]),
        s: v[1],
        feed: v[2],
        position: a3(&v[3..]),
        orientation: [v[6], v[7], v[8], v[9]],
        linear_velocity: a3(&v[10..]),
        angular_velocity: a3(&v[13..]),
        linear_acceleration: a3(&v[16..]),
        angular_acceleration: a3(&v[19..]),
        machine: row_machine(file, with_machine, line, v)?,
    })
}

/// A setpoint file read row by row ([`read_setpoints`] without holding the file or its rows), each setpoint
/// with its line number.
pub fn setpoint_rows<R: std::io::BufRead>(
    file: &str,
    reader: R,
) -> Result<impl Iterator<Item = Result<(usize, Setpoint), CsvError>>, CsvError> {
    stream_rows(file, reader, SETPOINT_HEADERS, setpoint_of)
}

/// Builds a row's value from (file, with_machine, line, step, values).
type MakeRow<T> = fn(&str, bool, usize, u64, &[f64]) -> Result<T, CsvError>;

/// The rows of a CSV file read one by one, each made by `make(file, with_machine, line, step, values)`
/// with its line number. Read errors of `reader` are reported as parse errors at their line.
fn stream_rows<R: std::io::BufRead, T>(
    file: &str,
    reader: R,
    accepted: &'static [(&'static str, bool)],
    make: MakeRow<T>,
) -> Result<impl Iterator<Item = Result<(usize, T), CsvError>>, CsvError> {
    let mut lines = reader.lines().enumerate();
    let head = match lines.next() {
        Some((_, Ok(h))) => Some(h),
        Some((_, Err(e))) => return Err(csv_error(file, 1, e.to_string())),
        None => None,
    };
    let (columns, with_machine) = header(file, head.as_deref(), accepted)?;
    let file = file.to_string();
    Ok(lines.filter_map(move |(i, l)| {
        let line = i + 1;
        let l = match l {
            Ok(l) => l,
            Err(e) => return Some(Err(csv_error(&file, line, e.to_string()))),
        };
        match row(&file, columns, line, &l) {
            Ok(None) => None,
            Ok(Some((step, v))) => {
                Some(make(&file, with_machine, line, step, &v).map(|x| (line, x)))
            }
            Err(e) => Some(Err(e)),
        }
    }))
}

/// Parse a TCP-state file ([`TCP_COLUMNS`], or [`LEGACY_TCP_COLUMNS`]: the job's tool and spindle).
pub fn read_tcp(file: &str, text: &str) -> Result<Vec<TcpState>, CsvError> {
    let (with_machine, r) = rows(file, text, TCP_HEADERS)?;
    r.into_iter()
        .map(|(line, step, v)| tcp_of(file, with_machine, line, step, &v))
        .collect()
}

/// The headers a TCP-state file may have (current first), each with whether it has the machine columns.
const TCP_HEADERS: &[(&str, bool)] = &[
    (TCP_COLUMNS, true),
    (UNITLESS_TCP_COLUMNS, true),
    (LEGACY_TCP_COLUMNS, false),
];

fn tcp_of(
    file: &str,
    with_machine: bool,
    line: usize,
    step: u64,
    v: &[f64],
) -> Result<TcpState, CsvError> {
    Ok(TcpState {
        header: Header::new(Role::Robot, 0, step, v[0]),
        position: a3(&v[1..]),
        orientation: [v[4], v[5], v[6], v[7]],
        linear_velocity: a3(&v[8..]),
        angular_velocity: a3(&v[11..]),
        machine: row_machine(file, with_machine, line, v)?,
    })
}

/// A TCP-state file read row by row ([`read_tcp`] without holding the file or its rows: a long run's file
/// is gigabytes). Read errors of `reader` are reported as parse errors at their line.
pub fn tcp_rows<R: std::io::BufRead>(
    file: &str,
    reader: R,
) -> Result<impl Iterator<Item = Result<TcpState, CsvError>>, CsvError> {
    Ok(stream_rows(file, reader, TCP_HEADERS, tcp_of)?.map(|r| r.map(|(_, t)| t)))
}

/// Parse a milling-force file.
pub fn read_forces(file: &str, text: &str) -> Result<Vec<MillingForce>, CsvError> {
    rows(
        file,
        text,
        &[(FORCE_COLUMNS, true), (UNITLESS_FORCE_COLUMNS, true)],
    )
    .map(|(_, r)| {
        r.into_iter()
            .map(|(_, step, v)| MillingForce {
                header: Header::new(Role::Cutter, 0, step, v[0]),
                force: a3(&v[1..]),
                moment: a3(&v[4..]),
                in_cut: (v[7] != 0.0) as u32,
                _reserved: 0,
                max_chip_thickness: v[8],
                removed_volume: v[9],
            })
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn setpoint_round_trip_is_exact() {
        let m = Setpoint {
            header: Header::new(Role::Optimiser, 0, 7, 7e-4),
            s: 0.1 / 3.0,
            feed: 0.0375,
            position: [1.4, -0.2, 1.0 / 7.0],
            orientation: [0.0, 1.0, 0.0, 0.0],
            ..Default::default()
        };
        let text = format!("{SETPOINT_COLUMNS}\n{}\n", setpoint_row(&m));
        let back = read_setpoints("sp.csv", &text).unwrap();
        assert_eq!(back, vec![m]);
    }

    fn machine() -> Machine {
        Machine {
            tool: 6,
            spindle: SpindleMode::Clockwise as u32,
            spindle_speed: 18_000.0 * std::f64::consts::PI / 30.0,
        }
    }

    #[test]
    fn machine_columns_round_trip_exactly() {
        let sp = Setpoint {
            header: Header::new(Role::Optimiser, 0, 3, 3e-4),
            s: 0.25 / 3.0,
            feed: 0.02,
            position: [1.4, -0.2, 0.3],
            orientation: [0.0, 1.0, 0.0, 0.0],
            machine: machine(),
            ..Default::default()
        };
        let text = format!("{SETPOINT_COLUMNS}\n{}\n", setpoint_row(&sp));
        assert!(text.starts_with(concat!(
            setpoint_motion_columns!(),
            ",tool,spindle,spindle_speed_rad_s\n"
        )));
        assert_eq!(read_setpoints("sp.csv", &text).unwrap(), vec![sp]);
        let tcp = TcpState {
            header: Header::new(Role::Robot, 0, 3, 3e-4),
            position: [1.4, -0.2, 1.0 / 3.0],
            orientation: [0.0, 1.0, 0.0, 0.0],
            machine: Machine {
                spindle: SpindleMode::Stopped as u32,
                spindle_speed: 0.0,
                ..machine()
            },
            ..Default::default()
        };
        let text = format!("{TCP_COLUMNS}\n{}\n", tcp_row(&tcp));
        assert_eq!(read_tcp("tcp.csv", &text).unwrap(), vec![tcp]);
    }

    #[test]
    fn tcp_rows_stream_what_read_tcp_reads_and_name_the_bad_line() {
        let tcp = |k: u64| TcpState {
            header: Header::new(Role::Robot, 0, k, k as f64 * 1e-4),
            position: [1.4, -0.2, 1.0 / (k + 3) as f64],
            orientation: [0.0, 1.0, 0.0, 0.0],
            machine: machine(),
            ..Default::default()
        };
        let body: String = (0..5).map(|k| format!("{}\n", tcp_row(&tcp(k)))).collect();
        let text = format!("{TCP_COLUMNS}\n{body}\n");
        let streamed: Vec<TcpState> = tcp_rows("tcp.csv", text.as_bytes())
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(streamed, read_tcp("tcp.csv", &text).unwrap());
        assert_eq!(streamed.len(), 5);
        let bad = text.replacen(",1,", ",x,", 1);
        let e = tcp_rows("tcp.csv", bad.as_bytes())
            .unwrap()
            .find_map(Result::err)
            .unwrap();
        assert_eq!((e.file.as_str(), e.line), ("tcp.csv", 2), "{e}");
        let e = tcp_rows("tcp.csv", "step,t\n".as_bytes()).err().unwrap();
        assert_eq!(e.line, 1);
        assert!(tcp_rows("tcp.csv", "".as_bytes()).is_err());
    }

    #[test]
    fn files_from_before_the_units_in_the_names_read_the_same() {
        let tcp = TcpState {
            header: Header::new(Role::Robot, 0, 3, 3e-4),
            position: [1.4, -0.2, 0.3],
            orientation: [0.0, 1.0, 0.0, 0.0],
            machine: machine(),
            ..Default::default()
        };
        let row = tcp_row(&tcp);
        let now = read_tcp("a.csv", &format!("{TCP_COLUMNS}\n{row}\n")).unwrap();
        let old = read_tcp("b.csv", &format!("{UNITLESS_TCP_COLUMNS}\n{row}\n")).unwrap();
        assert_eq!(now, old);
        assert_eq!(now, vec![tcp]);
        let f = MillingForce {
            header: Header::new(Role::Cutter, 0, 2, 2e-4),
            force: [1.0, -2.0, 3.5],
            moment: [0.1, 0.2, -0.3],
            in_cut: 1,
            _reserved: 0,
            max_chip_thickness: 4e-5,
            removed_volume: 1e-12,
        };
        let row = force_row(&f);
        let now = read_forces("f.csv", &format!("{FORCE_COLUMNS}\n{row}\n")).unwrap();
        let old = read_forces("g.csv", &format!("{UNITLESS_FORCE_COLUMNS}\n{row}\n")).unwrap();
        assert_eq!(now, old);
        assert_eq!(now, vec![f]);
        assert!(FORCE_COLUMNS.contains("fy_n") && SETPOINT_COLUMNS.contains("x_m,"));
    }

    #[test]
    fn files_without_machine_columns_read_as_the_jobs_tool_and_spindle() {
        let sp = "0,0,0,0.0375,1.45,0,0.3,0,1,0,0,0,0,0,0,0,0,0,0,0,0,0,0";
        let back =
            read_setpoints("old.csv", &format!("{LEGACY_SETPOINT_COLUMNS}\n{sp}\n")).unwrap();
        assert_eq!(back.len(), 1);
        assert_eq!(back[0].machine, Machine::default());
        assert_eq!(back[0].position, [1.45, 0.0, 0.3]);
        let tcp = "0,0,1.45,0,0.3,0,1,0,0,0,0,0,0,0,0";
        let back = read_tcp("old.csv", &format!("{LEGACY_TCP_COLUMNS}\n{tcp}\n")).unwrap();
        assert_eq!(back[0].machine, Machine::default());
        assert_eq!(back[0].position, [1.45, 0.0, 0.3]);
        // A legacy header with machine values, or the new header without them: the field count is located.
        let e = read_tcp("mix.csv", &format!("{TCP_COLUMNS}\n{tcp}\n")).unwrap_err();
        assert_eq!((e.line, e.message.as_str()), (2, "15 fields, expected 18"));
    }

    #[test]
    fn bad_machine_values_are_located() {
        let motion = "1.45,0,0.3,0,1,0,0,0,0,0,0,0,0";
        for (machine, what) in [
            ("1.5,1,0", "column tool: 1.5"),
            ("-1,1,0", "column tool: -1"),
            ("1,7,0", "column spindle: 7 is not a spindle mode"),
            ("1,1,-3", "column spindle_speed_rad_s: -3"),
        ] {
            let text = format!("{TCP_COLUMNS}\n0,0,{motion},0,0,0\n1,1e-4,{motion},{machine}\n");
            let e = read_tcp("tcp.csv", &text).unwrap_err().to_string();
            assert!(
                e.starts_with("tcp.csv:3: ") && e.contains(what),
                "{machine}: {e}"
            );
        }
        let e = read_tcp("tcp.csv", "step,t,x\n").unwrap_err().to_string();
        assert!(e.contains("from an earlier version"), "{e}");
    }

    #[test]
    fn bad_number_names_line_and_column() {
        let text = format!(
            "{TCP_COLUMNS}\n0,0,1,2,3,0,0,0,1,0,0,0,0,0,0,0,0,0\n1,1e-4,1,zz,3,0,0,0,1,0,0,0,0,0,0,0,0,0\n"
        );
        let e = read_tcp("tcp.csv", &text).unwrap_err().to_string();
        assert!(e.starts_with("tcp.csv:3:") && e.contains("column y"), "{e}");
    }
}
