//! Troubled areas (paper §2.2, first block of Fig. 2): "the resulting error is filtered using a moving average.
//! Then the sections of path where this error is above a threshold are saved to have their speed modified",
//! with the threshold at 50 µm, the Stäubli TX200 repeatability.
//!
//! Two steps, both on sampled signals of one compensated run:
//!
//! 1. [`centred_moving_average`] — a centred moving average over a window given in **seconds of trajectory
//!    time** (the window is a time span, not a number of samples, so it means the same at any time step).
//! 2. [`troubled_sections`] — on the (already averaged) error norm as a function of the path abscissa `s`:
//!    threshold crossing, padding, merging of close sections, clipping to an admissible `s` range.
//!
//! The reported sections are where the caller overlays one local LSPB speed level each (paper Eq. 5).

use serde::{Deserialize, Serialize};

use super::error::{check_finite, FeedrateError};

/// Centred moving average of `x(t)` over a window of `window` seconds of trajectory time.
///
/// Output sample `i` is the arithmetic mean of the input samples `j` with `|t_j − t_i| ≤ h_i`, where the
/// half-width is `h_i = min(window/2, t_i − t_0, t_last − t_i)`.
///
/// **Edge handling:** near the two ends the window is *shrunk symmetrically* so that it stays centred on `t_i`
/// (it is never truncated on one side only, which would bias the average toward the interior and shift any
/// slope). Consequences: the first and last outputs equal the raw samples; a signal that is linear in `t` on a
/// uniform grid is reproduced exactly everywhere; a constant is reproduced exactly on any grid.
///
/// A window of 0 (or shorter than the time step) returns the input unchanged. Window membership uses a
/// relative slack of 1e-9 of the record's duration so that samples exactly `window/2` away on a uniform grid are
/// included despite rounding of `t`.
///
/// * `t` — sample times (s), strictly increasing, finite.
/// * `x` — samples (any unit; here the TCP error norm in m), same length as `t`, finite.
/// * `window` — full window length (s), finite and ≥ 0.
///
/// Cost: O(N) with prefix sums (offline analysis, allocates the output and one prefix array).
pub fn centred_moving_average(
    t: &[f64],
    x: &[f64],
    window: f64,
) -> Result<Vec<f64>, FeedrateError> {
    if t.len() != x.len() {
        return Err(FeedrateError::LengthMismatch {
            what: "moving average t/x",
            left: t.len(),
            right: x.len(),
        });
    }
    if t.is_empty() {
        return Err(FeedrateError::Empty {
            what: "moving average t",
        });
    }
    if !(window.is_finite() && window >= 0.0) {
        return Err(FeedrateError::InvalidParameter {
            name: "window",
            value: window,
            reason: "must be finite and >= 0 (s)",
        });
    }
    check_finite("moving average t", t)?;
    check_finite("moving average x", x)?;
    for i in 1..t.len() {
        if t[i] <= t[i - 1] {
            return Err(FeedrateError::NotMonotonic {
                what: "moving average t",
                order: "strictly increasing",
                index: i,
                value: t[i],
                previous: t[i - 1],
            });
        }
    }
    let n = t.len();
    let (t0, t_last) = (t[0], t[n - 1]);
    let slack = 1e-9 * (t_last - t0);
    // prefix[k] = x_0 + … + x_{k−1}
    let mut prefix = Vec::with_capacity(n + 1);
    let mut acc = 0.0;
    prefix.push(acc);
    for &v in x {
        acc += v;
        prefix.push(acc);
    }
    // Both window edges t_i − h_i and t_i + h_i are non-decreasing in i (see the three regimes of h_i),
    // so two forward-only pointers find the index range [lo, hi).
    let mut out = Vec::with_capacity(n);
    let (mut lo, mut hi) = (0usize, 0usize);
    for i in 0..n {
        let h = (0.5 * window).min(t[i] - t0).min(t_last - t[i]);
        let (left, right) = (t[i] - h - slack, t[i] + h + slack);
        while lo < i && t[lo] < left {
            lo += 1;
        }
        if hi < i + 1 {
            hi = i + 1;
        }
        while hi < n && t[hi] <= right {
            hi += 1;
        }
        // a one-sample window returns the sample itself (exactly, not through the prefix difference)
        out.push(if hi - lo == 1 {
            x[i]
        } else {
            (prefix[hi] - prefix[lo]) / (hi - lo) as f64
        });
    }
    Ok(out)
}

/// Tuning of the troubled-area detection.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TroubledAreaParams {
    /// Error threshold (m), default 50e-6 (the TX200 repeatability used by the paper). A sample is *above* when
    /// its error is strictly greater than the threshold.
    pub threshold: f64,
    /// Padding (m of path abscissa), default 1e-3: added on each side of every raw above-threshold interval, so
    /// the speed change starts before the error rises and ends after it falls.
    pub padding: f64,
    /// Minimum gap (m of path abscissa), default 2e-3: two consecutive *padded* sections whose gap
    /// `next.s_a − prev.s_b` is smaller than this (overlap counts as a negative gap) are merged into one.
    pub min_gap: f64,
}

impl Default for TroubledAreaParams {
    fn default() -> Self {
        Self {
            threshold: 50e-6,
            padding: 1e-3,
            min_gap: 2e-3,
        }
    }
}

impl TroubledAreaParams {
    /// Checks the parameters: all finite, threshold ≥ 0, padding ≥ 0, min_gap ≥ 0.
    pub fn validate(&self) -> Result<(), FeedrateError> {
        for (name, value) in [
            ("threshold", self.threshold),
            ("padding", self.padding),
            ("min_gap", self.min_gap),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(FeedrateError::InvalidParameter {
                    name,
                    value,
                    reason: "must be finite and >= 0 (m)",
                });
            }
        }
        Ok(())
    }
}

/// One troubled section of the path: where one local speed level is applied.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TroubledSection {
    /// Start of the section along the path (m).
    pub s_a: f64,
    /// End of the section along the path (m), `s_b > s_a`.
    pub s_b: f64,
    /// Largest error of the input signal inside `[s_a, s_b]` (m).
    pub peak_error: f64,
    /// Abscissa of that largest error (m).
    pub s_peak: f64,
}

impl TroubledSection {
    /// Length of the section (m).
    pub fn length(&self) -> f64 {
        self.s_b - self.s_a
    }
}

/// Troubled sections of one run: where the (already moving-averaged) error norm exceeds the threshold.
///
/// * `s` — path abscissa of each sample (m), finite, non-decreasing (equal values are allowed, e.g. while the
///   robot dwells).
/// * `error` — error norm of each sample (m), finite, same length as `s`; pass the output of
///   [`centred_moving_average`] to follow the paper.
/// * `s_range` — `[s_min, s_max]` (m), finite with `s_min ≤ s_max`: the part of the path where a speed level
///   may be applied (e.g. excluding the path ends or the acceleration ramps of the feed profile).
///
/// Exactly what is done, in this order:
///
/// 1. **Raw intervals.** Every maximal run of consecutive samples with `error > threshold` gives one raw
///    interval. Its ends are the threshold crossings, located by linear interpolation in `s` between the last
///    sample at or below and the first sample above (and symmetrically at the end); a run that starts at the
///    first sample (ends at the last) starts (ends) at that sample's `s`.
/// 2. **Padding.** Each raw interval `[a, b]` becomes `[a − padding, b + padding]`.
/// 3. **Merging.** Scanning the padded intervals in order of `s`, an interval is merged into the previous one
///    when `a_next − b_prev < min_gap` (so overlapping padded intervals always merge); the merged interval
///    spans from the first start to the largest end.
/// 4. **Clipping.** Each merged interval is intersected with `[s_min, s_max]`. It is dropped when none of its
///    raw (unpadded) intervals touches `[s_min, s_max]` — so padding alone never creates a section — or when
///    the intersection has zero length.
/// 5. **Peak.** `peak_error` / `s_peak` are the largest `error` among the samples with `s` in `[s_a, s_b]`,
///    together with the error linearly interpolated at `s_a` and `s_b` (first occurrence on ties).
///
/// The result is sorted by `s_a`, non-overlapping (consecutive sections are at least `min_gap` apart before
/// clipping), and empty when no sample is above the threshold.
pub fn troubled_sections(
    s: &[f64],
    error: &[f64],
    s_range: [f64; 2],
    params: &TroubledAreaParams,
) -> Result<Vec<TroubledSection>, FeedrateError> {
    params.validate()?;
    if s.len() != error.len() {
        return Err(FeedrateError::LengthMismatch {
            what: "troubled sections s/error",
            left: s.len(),
            right: error.len(),
        });
    }
    if s.is_empty() {
        return Err(FeedrateError::Empty {
            what: "troubled sections s",
        });
    }
    check_finite("troubled sections s", s)?;
    check_finite("troubled sections error", error)?;
    check_finite("troubled sections s_range", &s_range)?;
    for i in 1..s.len() {
        if s[i] < s[i - 1] {
            return Err(FeedrateError::NotMonotonic {
                what: "troubled sections s",
                order: "non-decreasing",
                index: i,
                value: s[i],
                previous: s[i - 1],
            });
        }
    }
    let [s_min, s_max] = s_range;
    if s_min > s_max {
        return Err(FeedrateError::InvalidParameter {
            name: "s_range[0]",
            value: s_min,
            reason: "must be <= s_range[1]",
        });
    }
    let thr = params.threshold;
    let n = s.len();
    let crossing = |i: usize, j: usize| -> f64 {
        // error[i] and error[j] on opposite sides of thr (one of them > thr ≥ the other), so the divisor ≠ 0.
        let w = (thr - error[i]) / (error[j] - error[i]);
        s[i] + w * (s[j] - s[i])
    };

    // 1. raw intervals
    let mut raw: Vec<(f64, f64)> = Vec::new();
    let mut start: Option<f64> = None;
    for i in 0..n {
        let above = error[i] > thr;
        if above && start.is_none() {
            start = Some(if i == 0 { s[0] } else { crossing(i - 1, i) });
        }
        if above && (i + 1 == n || error[i + 1] <= thr) {
            let b = if i + 1 == n { s[i] } else { crossing(i, i + 1) };
            if let Some(a) = start.take() {
                raw.push((a, b));
            }
        }
    }

    // 2. padding and 3. merging; each merged interval remembers whether one of its raw parts touches s_range.
    let touches = |(a, b): (f64, f64)| b >= s_min && a <= s_max;
    let mut merged: Vec<(f64, f64, bool)> = Vec::new();
    for &(a, b) in &raw {
        let (pa, pb) = (a - params.padding, b + params.padding);
        match merged.last_mut() {
            Some(last) if pa - last.1 < params.min_gap => {
                last.1 = last.1.max(pb);
                last.2 |= touches((a, b));
            }
            _ => merged.push((pa, pb, touches((a, b)))),
        }
    }

    // 4. clipping and 5. peak
    let interp = |x: f64| -> f64 {
        // first index with s ≥ x; linear interpolation with the previous sample
        let j = s.partition_point(|&v| v < x);
        if j == 0 {
            error[0]
        } else if j == n {
            error[n - 1]
        } else if s[j] == s[j - 1] {
            error[j]
        } else {
            let w = (x - s[j - 1]) / (s[j] - s[j - 1]);
            error[j - 1] + w * (error[j] - error[j - 1])
        }
    };
    let mut sections = Vec::with_capacity(merged.len());
    for (pa, pb, touch) in merged {
        let (a, b) = (pa.max(s_min), pb.min(s_max));
        if !touch || b <= a {
            continue;
        }
        let (mut peak, mut s_peak) = (interp(a), a);
        let first = s.partition_point(|&v| v < a);
        for i in first..n {
            if s[i] > b {
                break;
            }
            if error[i] > peak {
                peak = error[i];
                s_peak = s[i];
            }
        }
        let eb = interp(b);
        if eb > peak {
            peak = eb;
            s_peak = b;
        }
        sections.push(TroubledSection {
            s_a: a,
            s_b: b,
            peak_error: peak,
            s_peak,
        });
    }
    Ok(sections)
}
