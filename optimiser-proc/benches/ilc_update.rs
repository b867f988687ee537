//! Cost of one axis of the ILC update (`ilc_band::solve`: the banded normal equations, factorised) against the
//! conjugate gradients it replaced (reproduced here, as they were: the operator applied as a sparse map and
//! whole-run convolutions, relative residual 1e-10, at most 500 iterations), compared in one run, at two sizes:
//! the paper case (67 nodes, 1262 samples) and a 10-minute program (22 000 nodes of 1 mm at 37.5 mm/s, 487 k
//! samples of 2 ms), the model's 400 taps. Both solve the same system; the bench checks they agree. At the
//! larger size the conjugate gradients are timed once (tens of seconds), the banded solve by criterion.

use criterion::{criterion_group, criterion_main, Criterion};
use optimiser_proc::ilc::convolve;
use optimiser_proc::ilc_band::{column, solve};

type Basis = Vec<(usize, Vec<f64>)>;

/// (hᵀ w)(n) = Σ_i h_i w(n + i): the convolution of the reversed sequence, reversed (as fast as `convolve`, as
/// the blocked correlation of the replaced code was).
fn correlate(h: &[f64], w: &[f64]) -> Vec<f64> {
    let rev: Vec<f64> = w.iter().rev().copied().collect();
    let mut c = convolve(h, &rev);
    c.reverse();
    c
}

/// x ↦ (ΦᵀĜᵀWĜΦ + ρI) x and the right-hand side −ΦᵀĜᵀW y: the system both solve.
fn operator<'a>(
    h: &'a [f64],
    phi: &'a Basis,
    weight: &'a [f64],
    rho: f64,
) -> impl Fn(&[f64]) -> Vec<f64> + 'a {
    move |x: &[f64]| {
        let len = weight.len();
        let mut u = vec![0.0; len];
        for ((k0, w), xi) in phi.iter().zip(x) {
            for (j, wj) in w.iter().enumerate() {
                u[k0 + j] += wj * xi;
            }
        }
        let v: Vec<f64> = convolve(h, &u)
            .iter()
            .zip(weight)
            .map(|(a, w)| a * w * w)
            .collect();
        let c = correlate(h, &v);
        phi.iter()
            .zip(x)
            .map(|((k0, w), xi)| {
                w.iter()
                    .enumerate()
                    .map(|(j, wj)| wj * c[k0 + j])
                    .sum::<f64>()
                    + rho * xi
            })
            .collect()
    }
}

fn rhs(h: &[f64], phi: &Basis, y: &[f64], weight: &[f64]) -> Vec<f64> {
    let v: Vec<f64> = y.iter().zip(weight).map(|(a, w)| -a * w * w).collect();
    let c = correlate(h, &v);
    phi.iter()
        .map(|(k0, w)| w.iter().enumerate().map(|(j, wj)| wj * c[k0 + j]).sum())
        .collect()
}

/// ‖A x − b‖ / ‖b‖.
fn residual(h: &[f64], phi: &Basis, y: &[f64], weight: &[f64], rho: f64, x: &[f64]) -> f64 {
    let (ax, b) = (operator(h, phi, weight, rho)(x), rhs(h, phi, y, weight));
    let r: f64 = ax.iter().zip(&b).map(|(a, b)| (a - b) * (a - b)).sum();
    (r / b.iter().map(|v| v * v).sum::<f64>()).sqrt()
}

fn cg(h: &[f64], phi: &Basis, y: &[f64], weight: &[f64], rho: f64) -> Vec<f64> {
    let op = operator(h, phi, weight, rho);
    let m = phi.len();
    let b = rhs(h, phi, y, weight);
    let mut x = vec![0.0; m];
    let mut r = b.clone();
    let mut p = r.clone();
    let mut rr: f64 = r.iter().map(|v| v * v).sum();
    let b2 = rr;
    for _ in 0..500 {
        if rr <= 1e-20 * b2 || rr == 0.0 {
            break;
        }
        let ap = op(&p);
        let alpha = rr / p.iter().zip(&ap).map(|(a, b)| a * b).sum::<f64>();
        for i in 0..m {
            x[i] += alpha * p[i];
            r[i] -= alpha * ap[i];
        }
        let rr_new: f64 = r.iter().map(|v| v * v).sum();
        for i in 0..m {
            p[i] = r[i] + rr_new / rr * p[i];
        }
        rr = rr_new;
    }
    x
}

/// A problem of `nodes` nodes every `per_node` samples (basis over ±2 nodes, a hat), a 400-tap lightly damped
/// mode as the model, every sample observed.
fn problem(nodes: usize, per_node: f64) -> (Vec<f64>, Basis, Vec<f64>, Vec<f64>, f64) {
    let h: Vec<f64> = (0..400)
        .map(|i| {
            let t = i as f64 * 2e-3;
            (-0.03 * 44.0 * t).exp() * (44.0 * t).sin() * 0.09
        })
        .collect();
    let len = (nodes as f64 * per_node) as usize + 600;
    let phi: Basis = (0..nodes)
        .map(|k| {
            let c = k as f64 * per_node;
            let k0 = (c - 2.0 * per_node).max(0.0) as usize;
            let k1 = ((c + 2.0 * per_node) as usize).min(len);
            let w = (k0..k1)
                .map(|n| (1.0 - (n as f64 - c).abs() / (2.0 * per_node)).max(0.0))
                .collect();
            (k0, w)
        })
        .collect();
    let y: Vec<f64> = (0..len).map(|n| 1e-4 * (n as f64 * 0.013).sin()).collect();
    let weight = vec![1.0; len];
    let col: f64 = phi
        .iter()
        .map(|(k0, w)| {
            column(&h, *k0, w, &weight)
                .1
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
        })
        .sum();
    let rho = 1e-3 * col / nodes as f64;
    (h, phi, y, weight, rho)
}

fn bench(c: &mut Criterion) {
    for (name, nodes, per_node) in [
        ("paper_67_nodes", 67, 13.3),
        ("10min_22000_nodes", 22_000, 13.3),
    ] {
        let (h, phi, y, weight, rho) = problem(nodes, per_node);
        let t = std::time::Instant::now();
        let x = solve(&h, &phi, &y, &weight, rho).expect("positive definite");
        let banded = t.elapsed();
        let t = std::time::Instant::now();
        let z = cg(&h, &phi, &y, &weight, rho);
        eprintln!(
            "{name}: one run each: banded {banded:?}, conjugate gradients {:?}",
            t.elapsed()
        );
        let scale = z.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let diff = x
            .iter()
            .zip(&z)
            .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
        let (rb, rc) = (
            residual(&h, &phi, &y, &weight, rho, &x),
            residual(&h, &phi, &y, &weight, rho, &z),
        );
        eprintln!(
            "{name}: largest difference banded − CG {diff:.2e} of {scale:.2e}; relative residual banded \
             {rb:.1e}, CG {rc:.1e}"
        );
        assert!(rb <= 1e-9 && rb <= rc.max(1e-12) * 10.0, "{rb} vs {rc}");
        let mut g = c.benchmark_group(format!("ilc_update_axis_{name}"));
        g.sample_size(10);
        g.bench_function("banded", |b| b.iter(|| solve(&h, &phi, &y, &weight, rho)));
        // (At the 10-minute size conjugate gradients take tens of seconds a solve: timed once above.)
        if nodes < 1000 {
            g.bench_function("conjugate_gradients", |b| {
                b.iter(|| cg(&h, &phi, &y, &weight, rho))
            });
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
