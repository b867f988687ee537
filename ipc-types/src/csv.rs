//! The messages in file form: one CSV row per message, so that robot-proc and cutter-proc can run on their
//! own from files (`standalone`) and files can be compared across runs. Columns are SI, world frame.
//! Floating-point values are written in Rust's shortest round-trip form, so reading back is exact.

use crate::messages::{Header, MillingForce, Setpoint, TcpState};
use crate::names::Role;

/// A CSV row could not be decoded.
#[derive(Debug, thiserror::Error)]
#[error("{file}:{line}: {message}")]
pub struct CsvError {
    pub file: String,
    pub line: usize,
    pub message: String,
}

/// Column names of a setpoint file.
pub const SETPOINT_COLUMNS: &str =
    "step,t,s,feed,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz,ax,ay,az,alx,aly,alz";
/// Column names of a TCP-state (pose) file.
pub const TCP_COLUMNS: &str = "step,t,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz";
/// Column names of a milling-force file.
pub const FORCE_COLUMNS: &str = "step,t,fx,fy,fz,mx,my,mz,in_cut,max_chip,removed_volume";

fn join(step: u64, vals: &[f64]) -> String {
    let mut s = step.to_string();
    for v in vals {
        s.push(',');
        s.push_str(&v.to_string());
    }
    s
}

/// One setpoint as a CSV row.
pub fn setpoint_row(m: &Setpoint) -> String {
    let mut v = vec![m.header.time, m.s, m.feed];
    v.extend(m.position);
    v.extend(m.orientation);
    v.extend(m.linear_velocity);
    v.extend(m.angular_velocity);
    v.extend(m.linear_acceleration);
    v.extend(m.angular_acceleration);
    join(m.header.step, &v)
}

/// One TCP state as a CSV row.
pub fn tcp_row(m: &TcpState) -> String {
    let mut v = vec![m.header.time];
    v.extend(m.position);
    v.extend(m.orientation);
    v.extend(m.linear_velocity);
    v.extend(m.angular_velocity);
    join(m.header.step, &v)
}

/// One milling force as a CSV row.
pub fn force_row(m: &MillingForce) -> String {
    let mut v = vec![m.header.time];
    v.extend(m.force);
    v.extend(m.moment);
    v.push(m.in_cut as f64);
    v.push(m.max_chip_thickness);
    v.push(m.removed_volume);
    join(m.header.step, &v)
}

/// Read the numeric rows of a CSV file whose header line is `columns`.
fn rows(file: &str, text: &str, columns: &str) -> Result<Vec<(usize, u64, Vec<f64>)>, CsvError> {
    let err = |line: usize, message: String| CsvError {
        file: file.to_string(),
        line,
        message,
    };
    let mut lines = text.lines().enumerate();
    let Some((_, head)) = lines.next() else {
        return Err(err(1, "empty file".into()));
    };
    if head.trim() != columns {
        return Err(err(
            1,
            format!("expected header {columns:?}, found {:?}", head.trim()),
        ));
    }
    let n = columns.split(',').count();
    let mut out = Vec::new();
    for (i, l) in lines {
        if l.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = l.split(',').map(str::trim).collect();
        if fields.len() != n {
            return Err(err(i + 1, format!("{} fields, expected {n}", fields.len())));
        }
        let step: u64 = fields[0]
            .parse()
            .map_err(|_| err(i + 1, format!("step {:?} is not an integer", fields[0])))?;
        let mut vals = Vec::with_capacity(n - 1);
        for (k, f) in fields[1..].iter().enumerate() {
            let v: f64 = f.parse().map_err(|_| {
                let col = columns.split(',').nth(k + 1).unwrap_or("?");
                err(i + 1, format!("column {col}: {f:?} is not a number"))
            })?;
            if !v.is_finite() {
                let col = columns.split(',').nth(k + 1).unwrap_or("?");
                return Err(err(i + 1, format!("column {col}: {f} is not finite")));
            }
            vals.push(v);
        }
        out.push((i + 1, step, vals));
    }
    Ok(out)
}

fn a3(v: &[f64]) -> [f64; 3] {
    [v[0], v[1], v[2]]
}

/// Parse a setpoint file.
pub fn read_setpoints(file: &str, text: &str) -> Result<Vec<Setpoint>, CsvError> {
    rows(file, text, SETPOINT_COLUMNS).map(|r| {
        r.into_iter()
            .map(|(_, step, v)| Setpoint {
                header: Header::new(Role::Optimiser, 0, step, v[0]),
                s: v[1],
                feed: v[2],
                position: a3(&v[3..]),
                orientation: [v[6], v[7], v[8], v[9]],
                linear_velocity: a3(&v[10..]),
                angular_velocity: a3(&v[13..]),
                linear_acceleration: a3(&v[16..]),
                angular_acceleration: a3(&v[19..]),
                // The CSV has no machine columns: the job's tool and spindle.
                machine: Default::default(),
            })
            .collect()
    })
}

/// Parse a TCP-state file.
pub fn read_tcp(file: &str, text: &str) -> Result<Vec<TcpState>, CsvError> {
    rows(file, text, TCP_COLUMNS).map(|r| {
        r.into_iter()
            .map(|(_, step, v)| TcpState {
                header: Header::new(Role::Robot, 0, step, v[0]),
                position: a3(&v[1..]),
                orientation: [v[4], v[5], v[6], v[7]],
                linear_velocity: a3(&v[8..]),
                angular_velocity: a3(&v[11..]),
                machine: Default::default(),
            })
            .collect()
    })
}

/// Parse a milling-force file.
pub fn read_forces(file: &str, text: &str) -> Result<Vec<MillingForce>, CsvError> {
    rows(file, text, FORCE_COLUMNS).map(|r| {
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

    #[test]
    fn bad_number_names_line_and_column() {
        let text = format!(
            "{TCP_COLUMNS}\n0,0,1,2,3,0,0,0,1,0,0,0,0,0,0\n1,1e-4,1,zz,3,0,0,0,1,0,0,0,0,0,0\n"
        );
        let e = read_tcp("tcp.csv", &text).unwrap_err().to_string();
        assert!(e.starts_with("tcp.csv:3:") && e.contains("column y"), "{e}");
    }
}
