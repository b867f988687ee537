//! Cost of the ILC's causal convolution (`ilc::convolve`, the product inside every conjugate-gradient
//! iteration of the update) at a 10-minute program's size — 487 k samples of 2 ms by the model's 400 taps —
//! against the one-output-at-a-time loop it replaced, compared in one run. Both give the same bits
//! (`ilc::tests::blocked_products_are_the_plain_ones`).

use criterion::{criterion_group, criterion_main, Criterion};
use optimiser_proc::ilc::convolve;

fn plain(h: &[f64], x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; x.len()];
    for (n, yn) in y.iter_mut().enumerate() {
        let m = h.len().min(n + 1);
        let mut acc = 0.0;
        for i in 0..m {
            acc += h[i] * x[n - i];
        }
        *yn = acc;
    }
    y
}

fn bench(c: &mut Criterion) {
    let h: Vec<f64> = (0..400).map(|i| (i as f64 * 0.37).sin()).collect();
    let x: Vec<f64> = (0..487_000).map(|i| (i as f64 * 0.011).cos()).collect();
    assert!(convolve(&h, &x) == plain(&h, &x));
    let mut g = c.benchmark_group("ilc_convolution_487k_x_400");
    g.sample_size(10);
    g.bench_function("blocked", |b| b.iter(|| convolve(&h, &x)));
    g.bench_function("plain", |b| b.iter(|| plain(&h, &x)));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
