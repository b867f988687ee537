//! Pins `compensation::mirror_in` (the re-compensation of the feedrate stage): only nodes whose abscissa lies in
//! one of the given sections (ends included) move, by exactly λ·ē_i with ē the node error smoothed over
//! `smoothing` in s (hand value for a quadratic error: e(s_i) + Q·2h²/3 inside the path, the raw error at the end
//! nodes where the window shrinks to zero); every other node keeps its previous displacement bit for bit, and the
//! speed profile and the nominal path (the error reference) are untouched.

use job::Job;
use nalgebra::Vector3;
use optimiser_proc::compensation::{mirror_in, CompensationParams};
use optimiser_proc::metrics::ErrorSample;

/// Error field e(s) = E0 + E1·s + Q·s² (m): linear interpolation between samples placed at the nodes is exact at
/// the nodes, and the centred 3-node average of the quadratic term adds Q·2h²/3 (h the node spacing).
const E0: [f64; 3] = [12e-6, -30e-6, 7e-6];
const E1: [f64; 3] = [1e-3, 2e-3, -5e-4];
const Q: [f64; 3] = [0.5, -1.0, 0.25];

fn field(s: f64) -> Vector3<f64> {
    Vector3::from_fn(|k, _| E0[k] + E1[k] * s + Q[k] * s * s)
}

/// A sample at abscissa s whose error nominal − actual is `e`.
fn rec(t: f64, s: f64, e: Vector3<f64>) -> ErrorSample {
    ErrorSample {
        t,
        s,
        error: e,
        in_cut: true,
    }
}

#[test]
fn mirror_in_moves_exactly_the_nodes_inside_the_sections() {
    let jp = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/jobs/short.toml");
    let (job, _) = Job::load(&jp).unwrap();
    let mut traj = job.try_trajectory().unwrap();
    let s: Vec<f64> = traj.path.node_abscissae().to_vec();
    let n = s.len();
    // 20 mm pass, nodes at most 1 mm apart (evenly): here 21 sections of 20/21 mm.
    assert!(n >= 21, "{n} nodes");
    let h = s[1] - s[0];
    // The documented 2 mm smoothing window then covers exactly the node and its two neighbours.
    assert!(h <= 1e-3 && 2.0 * h > 1e-3, "node spacing {h} m");
    for w in s.windows(2) {
        assert!((w[1] - w[0] - h).abs() < 1e-12, "even node spacing: {s:?}");
    }

    // A previous compensation on every node (what the rest of the path must keep).
    let d0: Vec<Vector3<f64>> = (0..n)
        .map(|i| Vector3::new(1e-6 * i as f64, -2e-6, 0.5e-6 * (i % 3) as f64))
        .collect();
    traj.path.set_node_displacements(&d0).unwrap();
    let before = traj.clone();

    // Records: a standstill at s = 0 with a wild error (ignored: s does not increase), then samples at every
    // node and half-way between nodes, then a standstill at the end (ignored too).
    let mut recs = vec![rec(0.0, 0.0, field(0.0)), rec(1e-4, 0.0, field(0.0) * 50.0)];
    for i in 1..n {
        let mid = 0.5 * (s[i - 1] + s[i]);
        recs.push(rec(recs.len() as f64 * 1e-4, mid, field(mid)));
        recs.push(rec(recs.len() as f64 * 1e-4, s[i], field(s[i])));
    }
    recs.push(rec(
        recs.len() as f64 * 1e-4,
        s[n - 1],
        field(s[n - 1]) * -40.0,
    ));

    let p = CompensationParams {
        relaxation: 0.6,
        ..Default::default()
    };
    assert_eq!(p.smoothing, 2e-3, "documented default smoothing width");
    // Sections (m): nodes 4..=8 (ends exactly on nodes, inclusive), node 12 alone, a section between nodes 15
    // and 16 (no node), and one starting at the path start (node 0, where the smoothing window shrinks to zero).
    let sections = [
        (s[4], s[8]),
        (s[12] - 1e-9, s[12] + 1e-9),
        (s[15] + 0.1e-3, s[15] + 0.9e-3),
        (-1e-3, s[1] - 0.5e-3),
    ];
    let inside: Vec<usize> = vec![0, 4, 5, 6, 7, 8, 12];
    mirror_in(&mut traj, &recs, &p, &sections).unwrap();

    let d = traj.path.node_displacements();
    for i in 0..n {
        if inside.contains(&i) {
            // Hand value of the smoothed node error: interior nodes average e over s_{i−1}, s_i, s_{i+1}
            // (E0 + E1·s is reproduced exactly, Q·s² gains Q·2h²/3); node 0 keeps its raw error.
            let smoothed = if i == 0 || i == n - 1 {
                field(s[i])
            } else {
                field(s[i]) + Vector3::from(Q) * (2.0 * h * h / 3.0)
            };
            let want = d0[i] + smoothed * 0.6;
            assert!(
                (d[i] - want).norm() < 1e-13,
                "node {i} (s = {} mm): δ = {:?}, want δ0 + λ·ē = {:?}",
                s[i] * 1e3,
                d[i],
                want
            );
            // The smoothing matters here (an update from the raw error would be off by λ·Q·2h²/3 ≈ 0.4 µm).
            if i != 0 {
                assert!(
                    (d[i] - (d0[i] + field(s[i]) * 0.6)).norm() > 1e-7,
                    "node {i}"
                );
            }
        } else {
            assert_eq!(
                d[i],
                d0[i],
                "node {i} (s = {} mm) must not move",
                s[i] * 1e3
            );
        }
        assert_eq!(
            traj.path.nominal_node_position(i).unwrap(),
            before.path.nominal_node_position(i).unwrap(),
            "nominal node {i} unchanged"
        );
        let moved = traj.path.node_position(i).unwrap() - before.path.node_position(i).unwrap();
        assert!(
            (moved - (d[i] - d0[i])).norm() < 1e-15,
            "node {i}: the node position moves by the displacement change"
        );
    }
    assert_eq!(traj.profile, before.profile, "speed profile untouched");

    // No section: nothing moves.
    let mut t2 = before.clone();
    mirror_in(&mut t2, &recs, &p, &[]).unwrap();
    assert_eq!(t2.path.node_displacements(), &d0[..]);
}
