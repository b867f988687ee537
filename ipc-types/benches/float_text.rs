//! The CSV rows of a run: one TCP-state row (17 numbers) written by `ipc_types::csv::tcp_row`
//! ([`ipc_types::float_text`]) against the same row written with `Display` (the text is the same, checked
//! here before timing), and the number alone both ways.

use std::fmt::Write;

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use ipc_types::{Header, Machine, TcpState};

/// A TCP state of the paper's pass at step k (values of its magnitudes: metres, unit quaternion, m/s, rad/s).
fn state(k: u64) -> TcpState {
    let t = k as f64 * 1e-4;
    TcpState {
        header: Header {
            step: k,
            time: t,
            ..Default::default()
        },
        position: [
            1.44244 + 0.0375 * t,
            1.2e-5 * (2356.0 * t).sin(),
            0.30407 - 3e-6 * t,
        ],
        orientation: [
            std::f64::consts::FRAC_1_SQRT_2,
            -0.7071067811865475,
            1e-9 * t,
            2e-7,
        ],
        linear_velocity: [0.0375 + 1e-4 * (2356.0 * t).cos(), 3e-4 * t, -1e-6],
        angular_velocity: [1e-5 * t, -2.5e-6, 0.0],
        machine: Machine {
            tool: 1,
            spindle: 1,
            spindle_speed: 1178.0972450961724,
        },
    }
}

/// The row as `Display` writes it (what `tcp_row` wrote before `float_text`).
fn display_row(m: &TcpState) -> String {
    let mut s = m.header.step.to_string();
    let v = [m.header.time]
        .into_iter()
        .chain(m.position)
        .chain(m.orientation)
        .chain(m.linear_velocity)
        .chain(m.angular_velocity)
        .chain([
            f64::from(m.machine.tool),
            f64::from(m.machine.spindle),
            m.machine.spindle_speed,
        ]);
    for x in v {
        let _ = write!(s, ",{x}");
    }
    s
}

fn bench(c: &mut Criterion) {
    let states: Vec<TcpState> = (0..1000).map(state).collect();
    for m in &states {
        assert_eq!(ipc_types::csv::tcp_row(m), display_row(m));
    }
    let mut g = c.benchmark_group("tcp_row_1000");
    g.bench_function("float_text", |b| {
        b.iter(|| {
            states
                .iter()
                .map(|m| ipc_types::csv::tcp_row(black_box(m)).len())
                .sum::<usize>()
        })
    });
    g.bench_function("display", |b| {
        b.iter(|| {
            states
                .iter()
                .map(|m| display_row(black_box(m)).len())
                .sum::<usize>()
        })
    });
    g.finish();
    let values: Vec<f64> = states.iter().flat_map(|m| m.position).collect();
    let mut g = c.benchmark_group("f64_3000");
    let mut s = String::with_capacity(1 << 16);
    g.bench_function("float_text", |b| {
        b.iter(|| {
            s.clear();
            for v in &values {
                ipc_types::float_text::push_f64(&mut s, black_box(*v));
            }
            s.len()
        })
    });
    g.bench_function("display", |b| {
        b.iter(|| {
            s.clear();
            for v in &values {
                let _ = write!(s, "{}", black_box(*v));
            }
            s.len()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
