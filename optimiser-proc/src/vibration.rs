//! Time-domain check of a run for growing vibration (regenerative chatter). The dexel stock keeps the surface
//! each flute leaves, so a run that chatters shows it in the TCP's motion: the vibration the previous tooth
//! left regenerates and grows instead of decaying (Tlusty; Altintas, *Manufacturing Automation*, ch. 4 —
//! the frequency-domain lobes of `robot-proc analyse --lobes` predict the same limit).
//!
//! Over the steps where the tool cuts, the vibration is the TCP error less its centred moving average over
//! [`WINDOW_S`] (which keeps the quasi-static deflection out: content above ≈ 1/WINDOW_S); its RMS is taken per
//! block of [`WINDOW_S`], and the growth rate σ (1/s) is the least-squares slope of ln RMS against time after
//! the entry transient (the first [`SKIP_BLOCKS`] blocks). The run is flagged when σ > [`MIN_GROWTH_PER_S`]
//! (the amplitude doubles within ≈ 0.35 s), the last block's RMS exceeds [`MIN_RMS_M`] and it is more than twice
//! the first block's: a decaying entry transient, a steady forced vibration at the tooth frequency and noise are
//! not flagged.

use serde::{Deserialize, Serialize};

use crate::metrics::ErrorSample;

/// Block length and moving-average window (s).
pub const WINDOW_S: f64 = 0.05;
/// Blocks skipped after the first in-cut step (the entry transient).
pub const SKIP_BLOCKS: usize = 2;
/// Smallest growth rate flagged (1/s).
pub const MIN_GROWTH_PER_S: f64 = 2.0;
/// Smallest final RMS flagged (m).
pub const MIN_RMS_M: f64 = 2e-6;

/// Vibration of a run while the tool cuts (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Vibration {
    /// RMS of the vibration in the first block after the entry transient (µm).
    pub first_rms_um: f64,
    /// RMS in the last block (µm).
    pub last_rms_um: f64,
    /// Growth rate σ of its amplitude (1/s): negative when it decays.
    pub growth_per_s: f64,
    /// The vibration grows: possible regenerative chatter.
    pub growing: bool,
}

/// The vibration of a run's records, `None` when it cuts for less than [`SKIP_BLOCKS`] + 3 blocks.
pub fn vibration(recs: &[ErrorSample]) -> Option<Vibration> {
    let cut: Vec<&ErrorSample> = recs.iter().filter(|r| r.in_cut).collect();
    if cut.len() < 3 {
        return None;
    }
    let dt = (cut[cut.len() - 1].t - cut[0].t) / (cut.len() - 1) as f64;
    if !(dt > 0.0 && dt.is_finite()) {
        return None;
    }
    let w = ((WINDOW_S / dt).round() as usize).max(2);
    let half = w / 2;
    let n = cut.len();
    if n < (SKIP_BLOCKS + 3) * w {
        return None;
    }
    // Prefix sums for the centred moving average of each error component.
    let mut prefix = vec![[0.0f64; 3]; n + 1];
    for (k, r) in cut.iter().enumerate() {
        let e = r.error();
        for a in 0..3 {
            prefix[k + 1][a] = prefix[k][a] + e[a];
        }
    }
    let mut sq = vec![0.0; n];
    for (k, r) in cut.iter().enumerate() {
        let (lo, hi) = (k.saturating_sub(half), (k + half + 1).min(n));
        let e = r.error();
        let mut s = 0.0;
        for a in 0..3 {
            let mean = (prefix[hi][a] - prefix[lo][a]) / (hi - lo) as f64;
            s += (e[a] - mean).powi(2);
        }
        sq[k] = s;
    }
    let blocks: Vec<(f64, f64)> = sq
        .chunks_exact(w)
        .enumerate()
        .skip(SKIP_BLOCKS)
        .map(|(b, c)| {
            let t = cut[b * w + w / 2].t;
            (t, (c.iter().sum::<f64>() / w as f64).sqrt())
        })
        .collect();
    if blocks.len() < 3 || blocks.iter().any(|(_, r)| *r <= 0.0) {
        return None;
    }
    let m = blocks.len() as f64;
    let (st, sl) = blocks
        .iter()
        .fold((0.0, 0.0), |(a, b), (t, r)| (a + t, b + r.ln()));
    let (tm, lm) = (st / m, sl / m);
    let (mut num, mut den) = (0.0, 0.0);
    for (t, r) in &blocks {
        num += (t - tm) * (r.ln() - lm);
        den += (t - tm) * (t - tm);
    }
    let growth = num / den;
    let (first, last) = (blocks[0].1, blocks[blocks.len() - 1].1);
    Some(Vibration {
        first_rms_um: first * 1e6,
        last_rms_um: last * 1e6,
        growth_per_s: growth,
        growing: growth > MIN_GROWTH_PER_S && last > MIN_RMS_M && last > 2.0 * first,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn records(amplitude: impl Fn(f64) -> f64) -> Vec<ErrorSample> {
        let dt = 1e-4;
        (0..20_000)
            .map(|k| {
                let t = k as f64 * dt;
                // Quasi-static deflection (100 µm, slowly varying) plus a 40 Hz vibration and the tooth
                // frequency's forced vibration (375 Hz, 1 µm, steady).
                let e = 100e-6
                    + 5e-6 * t
                    + amplitude(t) * (2.0 * std::f64::consts::PI * 40.0 * t).sin()
                    + 1e-6 * (2.0 * std::f64::consts::PI * 375.0 * t).sin();
                ErrorSample {
                    t,
                    s: t * 0.0375,
                    error: Vector3::new(0.0, e, 0.0),
                    in_cut: t > 0.1,
                }
            })
            .collect()
    }

    #[test]
    fn a_growing_vibration_is_flagged_a_decaying_or_steady_one_is_not() {
        let grow = vibration(&records(|t| 1e-6 * (3.0 * t).exp())).unwrap();
        assert!(grow.growing, "{grow:?}");
        assert!((grow.growth_per_s - 3.0).abs() < 0.5, "{grow:?}");
        let decay = vibration(&records(|t| 30e-6 * (-4.0 * t).exp())).unwrap();
        assert!(!decay.growing && decay.growth_per_s < 0.0, "{decay:?}");
        let steady = vibration(&records(|_| 3e-6)).unwrap();
        assert!(
            !steady.growing && steady.growth_per_s.abs() < 0.5,
            "{steady:?}"
        );
        // Too short a cut: no verdict.
        assert!(vibration(&records(|_| 1e-6)[..1500]).is_none());
    }
}
