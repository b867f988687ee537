//! The normal equations of the norm-optimal ILC update ([`crate::ilc`]) of one axis, assembled and solved
//! directly: (ΦᵀĜᵀWĜΦ + ρI) Δδ = −ΦᵀĜᵀW y.
//!
//! Column k of WĜΦ is the response of the FIR model to node k's basis function (the path's own interpolation
//! of a unit displacement of that node): it spans the few samples of the node's neighbourhood plus the model's
//! length. Two columns overlap only when their nodes are within that length of each other, so the matrix is
//! banded, with a band of about (model length × feed) / node spacing ≈ 30 nodes at the paper case's feed, and
//! the same on a 10-minute program of 22 000 nodes as on a pass of 70. Each column is computed over its own
//! support, only while the rows it overlaps are assembled (the memory is the band, not the run), and the
//! system is factorised by an envelope (profile) Cholesky factorisation, whose fill-in stays inside the
//! envelope of the matrix (George & Liu, *Computer Solution of Large Sparse Positive Definite Systems*,
//! Prentice-Hall 1981, ch. 4; Golub & Van Loan, *Matrix Computations*, 4th ed., §4.3 band Cholesky).
//! Cost: columns × band × support to assemble and columns × band² to factorise, against conjugate gradients'
//! iterations × samples × taps (`benches/ilc_update.rs`, at a 10-minute program's size: 0.9 s an axis, where
//! the conjugate gradients took 34 s and stopped at their 500-iteration cap).
//!

/// One column of W(h ∗ Φ): the first sample of its support and its values there ((h ∗ φ)(n)·w(n) for n in
/// [k0, k0 + |φ| − 1 + |h|), cut at the run's end). Each value sums h_i φ(n − i − k0) over i ascending, the
/// terms the whole-run convolution has that are not exact zeros, in its order.
pub fn column(h: &[f64], k0: usize, w: &[f64], weight: &[f64]) -> (usize, Vec<f64>) {
    if w.is_empty() || h.is_empty() {
        return (k0, Vec::new());
    }
    let last = k0 + w.len() - 1;
    let end = (last + h.len()).min(weight.len());
    let values = (k0..end)
        .map(|n| {
            let mut acc = 0.0;
            for (i, hi) in h
                .iter()
                .enumerate()
                .take((n - k0).min(h.len() - 1) + 1)
                .skip(n.saturating_sub(last))
            {
                acc += hi * w[n - i - k0];
            }
            acc * weight[n]
        })
        .collect();
    (k0, values)
}

/// Σ over the overlap of two columns of the products of their values.
fn dot(a: &(usize, Vec<f64>), b: &(usize, Vec<f64>)) -> f64 {
    let lo = a.0.max(b.0);
    let hi = (a.0 + a.1.len()).min(b.0 + b.1.len());
    (lo..hi).map(|n| a.1[n - a.0] * b.1[n - b.0]).sum()
}

/// Δδ of one axis: the solution of (ΦᵀĜᵀWĜΦ + ρI) Δδ = −ΦᵀĜᵀW y with the FIR taps `h`, the basis `phi`
/// (per node: its first sample and its weights, nodes in increasing s), the response `y` and the sample
/// weights `weight` (module doc). `None` where the factorisation meets a pivot that is not positive (ρ > 0
/// makes the matrix positive definite: only a non-finite input does it).
pub fn solve(
    h: &[f64],
    phi: &[(usize, Vec<f64>)],
    y: &[f64],
    weight: &[f64],
    rho: f64,
) -> Option<Vec<f64>> {
    let m = phi.len();
    let col = |k: usize| column(h, phi[k].0, &phi[k].1, weight);
    // The supports, sorted by their start as the nodes are; the longest bounds how far back a row reaches.
    let span: Vec<(usize, usize)> = phi
        .iter()
        .map(|(k0, w)| match (w.is_empty() || h.is_empty(), *k0) {
            (true, k0) => (k0, k0),
            (false, k0) => (k0, (k0 + w.len() - 1 + h.len()).min(weight.len())),
        })
        .collect();
    let longest = span.iter().map(|(a, b)| b - a).max().unwrap_or(0);
    // (Sorted as the nodes are along s; otherwise every earlier row is looked at and every column kept.)
    let sorted = span.windows(2).all(|w| w[0].0 <= w[1].0);
    // The envelope: row l's first column f(l), the lowest k ≤ l whose support overlaps l's (non-decreasing).
    let first: Vec<usize> = (0..m)
        .map(|l| {
            let (start, end) = span[l];
            let mut f = l;
            for k in (0..l).rev() {
                if sorted && span[k].0 + longest <= start {
                    break;
                }
                if start < end && span[k].0 < span[k].1 && span[k].1 > start {
                    f = k;
                }
            }
            f
        })
        .collect();
    // Assembly row by row, the columns of the band kept while a later row overlaps them.
    let mut rows: Vec<Vec<f64>> = Vec::with_capacity(m);
    let mut rhs = Vec::with_capacity(m);
    let mut band: std::collections::VecDeque<(usize, (usize, Vec<f64>))> = Default::default();
    for l in 0..m {
        while sorted && band.front().is_some_and(|(k, _)| *k < first[l]) {
            band.pop_front();
        }
        let cl = col(l);
        let mut row = vec![0.0; l - first[l] + 1];
        for (k, ck) in band.iter().filter(|(k, _)| *k >= first[l]) {
            row[k - first[l]] = dot(ck, &cl);
        }
        row[l - first[l]] = dot(&cl, &cl) + rho;
        rhs.push(
            -(0..cl.1.len())
                .map(|j| cl.1[j] * weight[cl.0 + j] * y[cl.0 + j])
                .sum::<f64>(),
        );
        rows.push(row);
        band.push_back((l, cl));
    }
    // Envelope Cholesky A = L Lᵀ in place.
    for i in 0..m {
        for j in first[i]..=i {
            let lo = first[i].max(first[j]);
            let mut s = rows[i][j - first[i]];
            for k in lo..j {
                s -= rows[i][k - first[i]] * rows[j][k - first[j]];
            }
            if j < i {
                rows[i][j - first[i]] = s / rows[j][j - first[j]];
            } else {
                if !(s > 0.0 && s.is_finite()) {
                    return None;
                }
                rows[i][i - first[i]] = s.sqrt();
            }
        }
    }
    // L z = b, then Lᵀ x = z.
    let mut z = rhs;
    for i in 0..m {
        let mut s = z[i];
        for k in first[i]..i {
            s -= rows[i][k - first[i]] * z[k];
        }
        z[i] = s / rows[i][i - first[i]];
    }
    for i in (0..m).rev() {
        z[i] /= rows[i][i - first[i]];
        let xi = z[i];
        for k in first[i]..i {
            z[k] -= rows[i][k - first[i]] * xi;
        }
    }
    Some(z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    /// A deterministic sequence in (−½, ½).
    fn rnd(z: &mut f64) -> f64 {
        *z = (*z * 3.9 * (1.0 - *z)).clamp(1e-6, 1.0 - 1e-6);
        *z - 0.5
    }

    /// The same system formed densely (every column a whole-run convolution) and solved by nalgebra's
    /// Cholesky: the independent oracle.
    fn dense(
        h: &[f64],
        phi: &[(usize, Vec<f64>)],
        y: &[f64],
        weight: &[f64],
        rho: f64,
    ) -> Vec<f64> {
        let (len, m) = (y.len(), phi.len());
        let mut g = DMatrix::<f64>::zeros(len, m);
        for (k, (k0, w)) in phi.iter().enumerate() {
            let mut u = vec![0.0; len];
            for (j, wj) in w.iter().enumerate() {
                u[k0 + j] = *wj;
            }
            for n in 0..len {
                let mut acc = 0.0;
                for (i, hi) in h.iter().enumerate().take(n + 1) {
                    acc += hi * u[n - i];
                }
                g[(n, k)] = acc * weight[n];
            }
        }
        let wy = DVector::from_iterator(len, (0..len).map(|n| -y[n] * weight[n]));
        let a = g.transpose() * &g + DMatrix::<f64>::identity(m, m) * rho;
        let b = g.transpose() * wy;
        a.cholesky().unwrap().solve(&b).iter().copied().collect()
    }

    #[test]
    fn the_banded_solution_is_the_dense_one() {
        let mut z = 0.37;
        // Nodes every 9 samples, each basis function over ±2 nodes (like the path's), a 40-tap model, a gap in
        // the observed samples (weight 0), a shorter basis at each end of the run.
        for (nodes, taps, len, rho) in [
            (12_usize, 40, 150_usize, 1e-3),
            (40, 25, 420, 1e-6),
            (3, 60, 40, 1e-2),
        ] {
            let h: Vec<f64> = (0..taps)
                .map(|i| rnd(&mut z) * (-(i as f64) / 15.0).exp())
                .collect();
            let y: Vec<f64> = (0..len).map(|_| rnd(&mut z)).collect();
            let weight: Vec<f64> = (0..len)
                .map(|n| {
                    if (len / 3..len / 2).contains(&n) {
                        0.0
                    } else {
                        1.0
                    }
                })
                .collect();
            let phi: Vec<(usize, Vec<f64>)> = (0..nodes)
                .map(|k| {
                    let k0 = (9 * k).saturating_sub(18).min(len - 1);
                    let k1 = (9 * k + 18).min(len);
                    (k0, (k0..k1).map(|_| rnd(&mut z) + 0.6).collect())
                })
                .collect();
            let col = column_sum(&h, &phi, &weight);
            let rho = rho * col / nodes as f64;
            let x = solve(&h, &phi, &y, &weight, rho).unwrap();
            let d = dense(&h, &phi, &y, &weight, rho);
            let scale = d.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            for (a, b) in x.iter().zip(&d) {
                assert!((a - b).abs() <= 1e-9 * scale, "{a} vs {b} (scale {scale})");
            }
        }
    }

    fn column_sum(h: &[f64], phi: &[(usize, Vec<f64>)], weight: &[f64]) -> f64 {
        phi.iter()
            .map(|(k0, w)| {
                column(h, *k0, w, weight)
                    .1
                    .iter()
                    .map(|v| v * v)
                    .sum::<f64>()
            })
            .sum()
    }

    #[test]
    fn an_empty_basis_function_keeps_its_node_and_nonfinite_data_is_refused() {
        let h = [1.0, 0.5];
        let weight = [1.0; 6];
        let phi = vec![(0, vec![1.0, 0.5]), (2, Vec::new()), (3, vec![1.0])];
        let y = [1.0, 2.0, 0.0, -1.0, 0.0, 0.0];
        let x = solve(&h, &phi, &y, &weight, 1e-3).unwrap();
        assert_eq!(x[1], 0.0, "{x:?}");
        let d = dense(&h, &phi, &y, &weight, 1e-3);
        assert!(
            x.iter().zip(&d).all(|(a, b)| (a - b).abs() < 1e-12),
            "{x:?} vs {d:?}"
        );
        assert_eq!(solve(&h, &phi, &y, &weight, f64::NAN), None);
    }
}
