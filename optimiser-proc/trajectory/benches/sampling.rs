//! Speed of the per-step work of optimiser-proc: setpoint evaluation (profile Eq. 5 + path s → u inversion +
//! Hermite evaluation) on the paper's case, a full sampling at dt = 1e-4 s, and a full node re-compensation.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use trajectory::{Overlay, PathParameters, ProfileLimits, Trajectory};

fn paper_case() -> Trajectory {
    let mut t = Trajectory::straight_line(
        Vector3::new(0.80, -0.10, 0.30),
        Vector3::new(0.95, -0.10, 0.30),
        0.0375,
        &PathParameters::default(),
        ProfileLimits::default(),
    )
    .expect("paper case");
    t.set_overlays(&[
        Overlay::inside(0.01, 0.03, 0.03),
        Overlay::inside(0.13, 0.145, 0.045),
    ])
    .expect("overlays");
    t
}

fn bench(c: &mut Criterion) {
    let traj = paper_case();
    let tmid = 0.37 * traj.duration();
    c.bench_function("setpoint_at (straight pass)", |b| {
        b.iter(|| black_box(traj.setpoint_at(black_box(tmid))))
    });
    c.bench_function("sample 0.15 m at dt = 1e-4 s (41k setpoints)", |b| {
        b.iter(|| black_box(traj.sample(1e-4).expect("sample").len()))
    });
    let d: Vec<Vector3<f64>> = traj
        .path
        .node_abscissae()
        .iter()
        .map(|s| Vector3::new(0.0, 1e-4 * s, 0.0))
        .collect();
    let mut path = traj.path.clone();
    c.bench_function("set_node_displacements (151 nodes)", |b| {
        b.iter(|| path.set_node_displacements(black_box(&d)).expect("edit"))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
