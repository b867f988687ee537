//! Machining-error indices of one trajectory stage (paper §2.2 and §3): the cutting error
//! e = nominal − actual TCP position (position only, as the paper does for linear paths), the cutting interval
//! [t_m0, t_mf], the cord error (paper Eq. 6), the accumulated error (paper Eq. 7), the RMS error, the share of the
//! path below the acceptance threshold and the distribution in 50 µm groups (Fig. 5), and the gains of Table 2.
//!
//! Everything is computed in SI (m, s); the results of [`StageMetrics`] carry the unit in their field name
//! (µm, mm², s, fractions 0..1).
//!
//! # Cutting interval and cord error (Eq. 6)
//! [t_m0, t_mf] runs from the first to the last sample flagged `in_cut` (out-of-cut samples in between, e.g. a tool
//! that briefly leaves the stock, stay inside the interval). The cord error is max ‖e(t)‖ over **all time samples**
//! of that interval, standstill samples included.
//!
//! # Accumulated error (Eq. 7) on fixed stations in s — a documented choice
//! Eq. 7 sums ‖e_k‖² over the n_eval "evaluations". Summed over time samples, a slower run would hold more samples on
//! the same piece of path and get a larger e_acc for the same error profile, so runs with different feedrates (the
//! whole point of the feedrate stage) would not compare fairly. Here the evaluations are **stations at fixed, evenly
//! spaced abscissae** s_k = k·Δs (k integer, anchored at s = 0, so that two runs share their stations exactly) that
//! lie inside the s-range [s(t_m0), max s] of the cutting interval. ‖e‖ at a station is the linear interpolation in s
//! of ‖e‖ between the two time samples that bracket it. Then
//!
//! e_acc = Σ_k ‖e(s_k)‖²   (m², reported in mm²),
//!
//! which depends on the path error profile only, not on the feed or the time step. Its value scales with 1/Δs:
//! compare stages only at the same spacing (the gains of Table 2 are ratios, so they do not depend on Δs once it
//! resolves the error profile). The RMS, the share below the threshold and the histogram are taken over the same
//! stations, so they are shares *of the path length*, as in Fig. 5.
//!
//! # Common station range
//! A run's own cutting interval depends on the run: a compensated path may graze the finished wall after the exit
//! and so lengthen its interval, adding stations the other runs do not have, and the gains of Table 2 would then
//! compare sums over different pieces of path. The workflow therefore evaluates every run of a job on the same
//! s-range — the **nominal engagement** of the job (where the nominal tool meets the initial stock, reported by
//! cutter-proc in the handshake) — with [`stage_metrics_in`] / [`station_errors_in`]: the stations are the s_k of
//! that range covered by the run's samples (all samples of the run, in or out of cut, since the error of the path
//! is what is measured there). The cord error (Eq. 6) stays defined on each run's own cutting interval, as in the paper.
//!
//! # Standstill and non-increasing s
//! The commanded abscissa s(t) may stay constant (dwell, start of a blend) or, in principle, step back. For the
//! station metrics only the samples that strictly increase the running maximum of s are kept (the first sample that
//! reaches a new s wins; later samples at the same or a smaller s are skipped), which makes ‖e‖(s) a function on an
//! increasing abscissa. The skipped samples still count for the cord error, which is defined on time.
//!
//! The centred moving average of ‖e‖ that finds the troubled areas of the feedrate stage is
//! [`crate::feedrate::centred_moving_average`].

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Upper bound on the number of stations or histogram bins one call may allocate (guards against a spacing of
/// nearly zero).
pub const MAX_STATIONS: usize = 10_000_000;

/// Relative tolerance used when deciding whether a station lies on an interval bound (absorbs the rounding of
/// s = k·Δs).
const BOUND_REL_TOL: f64 = 1e-9;

/// One time sample of the cutting error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ErrorSample {
    /// Trajectory time (s).
    pub t: f64,
    /// Commanded curvilinear abscissa s(t) (m).
    pub s: f64,
    /// Cutting error e = nominal − actual TCP position (m), world frame.
    pub error: Vector3<f64>,
    /// Whether the cutter reported engagement at this sample.
    pub in_cut: bool,
}

impl ErrorSample {
    /// The cutting error e (m), as [`crate::record::StepRecord::error`].
    pub fn error(&self) -> Vector3<f64> {
        self.error
    }
}

/// Errors of the metric computations; each carries what was wrong and where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MetricsError {
    /// A parameter is out of its admissible range.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Value given.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
    /// No sample is flagged `in_cut`, so [t_m0, t_mf] does not exist.
    #[error("no sample is in cut: the cutting interval [t_m0, t_mf] is empty")]
    NoCuttingInterval,
    /// A sample holds NaN or an infinity.
    #[error("sample {index}: {field} is not finite")]
    NonFinite {
        /// Sample index in the slice given.
        index: usize,
        /// Which field (`t`, `s`, `error`, or `value`).
        field: &'static str,
    },
    /// The s-range of the cutting interval holds no station s_k = k·Δs.
    #[error(
        "the cut s-range [{s_start_m} m, {s_end_m} m] holds no station of spacing {spacing_m} m"
    )]
    NoStations {
        /// s at the start of the cut (m).
        s_start_m: f64,
        /// Largest s in the cut (m).
        s_end_m: f64,
        /// Station spacing (m).
        spacing_m: f64,
    },
    /// The spacing or bin width would need more than [`MAX_STATIONS`] entries.
    #[error("{what}: {count} entries exceed the limit of {limit}")]
    TooMany {
        /// Stations or histogram bins.
        what: &'static str,
        /// Entries required.
        count: f64,
        /// Limit ([`MAX_STATIONS`]).
        limit: usize,
    },
    /// A histogram input value is negative (error norms are ≥ 0).
    #[error("histogram value {index} is negative: {value}")]
    NegativeValue {
        /// Index of the value.
        index: usize,
        /// The value.
        value: f64,
    },
}

/// Parameters of the stage metrics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MetricsParams {
    /// Spacing Δs of the evaluation stations along the path (m); default 1e-4 (0.1 mm). Stations are s_k = k·Δs.
    pub station_spacing_m: f64,
    /// Acceptance threshold on ‖e‖ (m); default 50e-6 (50 µm, the TX200 repeatability used by the paper).
    pub threshold_m: f64,
    /// Width of the histogram groups (m); default 50e-6 (the paper's 50 µm groups of Fig. 5).
    pub histogram_bin_m: f64,
}

impl Default for MetricsParams {
    fn default() -> Self {
        Self {
            station_spacing_m: 1e-4,
            threshold_m: 50e-6,
            histogram_bin_m: 50e-6,
        }
    }
}

impl MetricsParams {
    /// Check every field (spacing and bin width finite and > 0, threshold finite and ≥ 0).
    pub fn validate(&self) -> Result<(), MetricsError> {
        positive("station_spacing_m", self.station_spacing_m)?;
        positive("histogram_bin_m", self.histogram_bin_m)?;
        if !(self.threshold_m.is_finite() && self.threshold_m >= 0.0) {
            return Err(MetricsError::InvalidParameter {
                name: "threshold_m",
                value: self.threshold_m,
                reason: "must be finite and >= 0",
            });
        }
        Ok(())
    }
}

fn positive(name: &'static str, value: f64) -> Result<(), MetricsError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(MetricsError::InvalidParameter {
            name,
            value,
            reason: "must be finite and > 0",
        })
    }
}

/// The cutting interval: indices (first, last) of the first and last sample flagged `in_cut`, inclusive;
/// `None` when the tool never cuts.
pub fn cutting_interval(samples: &[ErrorSample]) -> Option<(usize, usize)> {
    let first = samples.iter().position(|x| x.in_cut)?;
    let last = samples.iter().rposition(|x| x.in_cut)?;
    Some((first, last))
}

/// The largest error of a signal and where it occurs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    /// max ‖e‖ (m).
    pub error_m: f64,
    /// Index of the sample holding it (first one on ties), in the slice given.
    pub index: usize,
}

/// Cord error, paper Eq. 6: max ‖e(t)‖ over all time samples of [t_m0, t_mf], with its sample index.
pub fn cord_error(samples: &[ErrorSample]) -> Result<Peak, MetricsError> {
    let (a, b) = cutting_interval(samples).ok_or(MetricsError::NoCuttingInterval)?;
    check_finite(samples, a, b)?;
    let mut peak = Peak {
        error_m: samples[a].error.norm(),
        index: a,
    };
    for (i, x) in samples.iter().enumerate().take(b + 1).skip(a + 1) {
        let e = x.error.norm();
        if e > peak.error_m {
            peak = Peak {
                error_m: e,
                index: i,
            };
        }
    }
    Ok(peak)
}

fn check_finite(samples: &[ErrorSample], a: usize, b: usize) -> Result<(), MetricsError> {
    for (i, x) in samples.iter().enumerate().take(b + 1).skip(a) {
        if !x.t.is_finite() {
            return Err(MetricsError::NonFinite {
                index: i,
                field: "t",
            });
        }
        if !x.s.is_finite() {
            return Err(MetricsError::NonFinite {
                index: i,
                field: "s",
            });
        }
        if !x.error.iter().all(|c| c.is_finite()) {
            return Err(MetricsError::NonFinite {
                index: i,
                field: "error",
            });
        }
    }
    Ok(())
}

/// ‖e‖ at the fixed stations s_k = k·Δs of the cutting interval (see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StationErrors {
    /// Station spacing Δs (m).
    pub spacing_m: f64,
    /// Station abscissae s_k (m), increasing.
    pub s_m: Vec<f64>,
    /// ‖e‖ at each station (m), interpolated linearly in s.
    pub error_m: Vec<f64>,
}

impl StationErrors {
    /// Number of stations.
    pub fn len(&self) -> usize {
        self.s_m.len()
    }

    /// Whether there is no station (never the case for a value returned by [`station_errors`]).
    pub fn is_empty(&self) -> bool {
        self.s_m.is_empty()
    }

    /// Accumulated error, paper Eq. 7, over the stations: Σ ‖e_k‖² (m²).
    pub fn accumulated_m2(&self) -> f64 {
        self.error_m.iter().map(|e| e * e).sum()
    }

    /// RMS of ‖e‖ over the stations (m); 0 without stations.
    pub fn rms_m(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            (self.accumulated_m2() / self.len() as f64).sqrt()
        }
    }

    /// Share (0..1) of the stations with ‖e‖ strictly below `threshold_m` (m); 0 without stations.
    pub fn share_below(&self, threshold_m: f64) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            self.error_m.iter().filter(|&&e| e < threshold_m).count() as f64 / self.len() as f64
        }
    }

    /// (s, ‖e‖) pairs (m, m), e.g. for [`crate::plots::plot_error_along_s`].
    pub fn points(&self) -> Vec<(f64, f64)> {
        self.s_m
            .iter()
            .copied()
            .zip(self.error_m.iter().copied())
            .collect()
    }
}

/// ‖e‖ at the stations s_k = k·Δs (Δs = `spacing_m`, m) inside the s-range of the cutting interval, by linear
/// interpolation in s over the samples of strictly increasing s (module doc: standstill handling).
pub fn station_errors(
    samples: &[ErrorSample],
    spacing_m: f64,
) -> Result<StationErrors, MetricsError> {
    station_errors_in(samples, spacing_m, None)
}

/// [`station_errors`] on a given s-range `[s_lo, s_hi]` (m) instead of the run's own cutting interval: the
/// stations of that range that the run's samples cover (module doc: "Common station range"). `None` = the
/// cutting interval.
pub fn station_errors_in(
    samples: &[ErrorSample],
    spacing_m: f64,
    range_m: Option<(f64, f64)>,
) -> Result<StationErrors, MetricsError> {
    positive("station_spacing_m", spacing_m)?;
    let (a, b) = match range_m {
        None => cutting_interval(samples).ok_or(MetricsError::NoCuttingInterval)?,
        Some((lo, hi)) => {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(MetricsError::InvalidParameter {
                    name: "station range",
                    value: hi - lo,
                    reason: "must be a finite range s_lo <= s_hi",
                });
            }
            if samples.is_empty() {
                return Err(MetricsError::NoCuttingInterval);
            }
            (0, samples.len() - 1)
        }
    };
    check_finite(samples, a, b)?;

    // Keep the samples that strictly increase the running maximum of s.
    let mut pts: Vec<(f64, f64)> = Vec::with_capacity(b - a + 1);
    for x in &samples[a..=b] {
        if pts.last().is_none_or(|&(s_prev, _)| x.s > s_prev) {
            pts.push((x.s, x.error.norm()));
        }
    }
    let (mut s_lo, mut s_hi) = (pts[0].0, pts[pts.len() - 1].0);
    if let Some((lo, hi)) = range_m {
        s_lo = s_lo.max(lo);
        s_hi = s_hi.min(hi);
    }

    let k_lo = (s_lo / spacing_m - BOUND_REL_TOL).ceil();
    let k_hi = (s_hi / spacing_m + BOUND_REL_TOL).floor();
    let no_stations = MetricsError::NoStations {
        s_start_m: s_lo,
        s_end_m: s_hi,
        spacing_m,
    };
    // (s_hi < s_lo: a station range that ends before the samples reach it.)
    if k_hi < k_lo || s_hi < s_lo {
        return Err(no_stations);
    }
    let count = k_hi - k_lo + 1.0;
    // Integers in f64 are exact below 2^53; stay well under it.
    if count > MAX_STATIONS as f64 || k_lo.abs().max(k_hi.abs()) > 2f64.powi(50) {
        return Err(MetricsError::TooMany {
            what: "stations",
            count,
            limit: MAX_STATIONS,
        });
    }
    let n = count as usize;

    let mut s_out = Vec::with_capacity(n);
    let mut e_out = Vec::with_capacity(n);
    let mut j = 0usize; // pts[j].0 <= s < pts[j + 1].0 (or j = last)
    for i in 0..n {
        // Clamp so that rounding of k·Δs never extrapolates.
        let s = ((k_lo + i as f64) * spacing_m).clamp(s_lo, s_hi);
        while j + 1 < pts.len() && pts[j + 1].0 <= s {
            j += 1;
        }
        let e = if j + 1 < pts.len() {
            let (s0, e0) = pts[j];
            let (s1, e1) = pts[j + 1];
            let w = (s - s0) / (s1 - s0);
            e0 + w * (e1 - e0)
        } else {
            pts[j].1
        };
        s_out.push(s);
        e_out.push(e);
    }
    Ok(StationErrors {
        spacing_m,
        s_m: s_out,
        error_m: e_out,
    })
}

/// Distribution of ‖e‖ in groups of equal width: bins [0, w), [w, 2w), … up to the bin holding the largest value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Histogram {
    /// Group width (µm), rounded to 1e-9 µm.
    pub bin_width_um: f64,
    /// Bin edges (µm, rounded to 1e-9 µm): 0, w, 2w, …; one more than the number of bins.
    pub bin_edges_um: Vec<f64>,
    /// Number of values in each bin [edge_j, edge_j+1).
    pub counts: Vec<usize>,
    /// Share (0..1) of the values in each bin; sums to 1 (all 0 when there is no value).
    pub fractions: Vec<f64>,
}

impl Histogram {
    /// Histogram of non-negative values (m) in bins of `bin_width_m` (m). The number of bins is
    /// ⌊max/w⌋ + 1 (at least one), so the largest value falls in the last bin.
    pub fn from_values(values_m: &[f64], bin_width_m: f64) -> Result<Self, MetricsError> {
        positive("histogram_bin_m", bin_width_m)?;
        let mut max = 0.0f64;
        for (i, &v) in values_m.iter().enumerate() {
            if !v.is_finite() {
                return Err(MetricsError::NonFinite {
                    index: i,
                    field: "value",
                });
            }
            if v < 0.0 {
                return Err(MetricsError::NegativeValue { index: i, value: v });
            }
            max = max.max(v);
        }
        let bins_f = (max / bin_width_m).floor() + 1.0;
        if bins_f > MAX_STATIONS as f64 {
            return Err(MetricsError::TooMany {
                what: "histogram bins",
                count: bins_f,
                limit: MAX_STATIONS,
            });
        }
        let bins = bins_f as usize;
        let mut counts = vec![0usize; bins];
        for &v in values_m {
            let k = ((v / bin_width_m).floor() as usize).min(bins - 1);
            counts[k] += 1;
        }
        let n = values_m.len();
        let fractions = counts
            .iter()
            .map(|&c| if n == 0 { 0.0 } else { c as f64 / n as f64 })
            .collect();
        // Edges in µm rounded to 1e-9 µm, so that 50 µm prints as 50 and not 49.99999999999999.
        let to_um = |x_m: f64| (x_m * 1e15).round() / 1e9;
        let bin_width_um = to_um(bin_width_m);
        let bin_edges_um = (0..=bins).map(|j| to_um(j as f64 * bin_width_m)).collect();
        Ok(Self {
            bin_width_um,
            bin_edges_um,
            counts,
            fractions,
        })
    }

    /// Number of bins.
    pub fn bins(&self) -> usize {
        self.counts.len()
    }

    /// Share (0..1) of the values below each bin edge: [0, f0, f0 + f1, …, 1]; same length as `bin_edges_um`
    /// (the "evolution of the proportion" of Fig. 5a).
    pub fn cumulative_below(&self) -> Vec<f64> {
        let mut acc = 0.0;
        std::iter::once(0.0)
            .chain(self.fractions.iter().map(|f| {
                acc += f;
                acc
            }))
            .collect()
    }
}

/// The indices of one trajectory stage (initial, compensated, optimised), as written to `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageMetrics {
    /// Cord error, paper Eq. 6: max ‖e‖ over [t_m0, t_mf] (µm).
    pub cord_error_um: f64,
    /// Accumulated error, paper Eq. 7, over the stations (mm²); depends on the station spacing.
    pub accumulated_error_mm2: f64,
    /// RMS of ‖e‖ over the stations (µm).
    pub rms_error_um: f64,
    /// Share (0..1) of the stations with ‖e‖ below the threshold.
    pub share_below_threshold: f64,
    /// Cycle time of the trajectory (s), as given by the caller.
    pub cycle_time_s: f64,
    /// Distribution of ‖e‖ over the stations (Fig. 5).
    pub histogram: Histogram,
    /// Number of stations n_eval of Eq. 7.
    pub stations: usize,
    /// Start of cutting t_m0 (s).
    pub t_cut_start_s: f64,
    /// End of cutting t_mf (s).
    pub t_cut_end_s: f64,
    /// Gains of this stage over the earlier ones (Table 2), filled by the workflow once they exist: for
    /// `compensated` the `*_vs_initial` pair, for `optimised` all four.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gains: Option<Gains>,
    /// The figures of each cutting section (machining pass), when the run was evaluated on sections
    /// ([`crate::sections::section_metrics`]); empty otherwise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sections: Vec<crate::sections::SectionMetrics>,
    /// Growth of the vibration while cutting (regenerative chatter check, [`crate::vibration`]), filled by
    /// the workflow for each finished stage.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vibration: Option<crate::vibration::Vibration>,
}

/// Compute the [`StageMetrics`] of a run from its error samples; `cycle_time_s` (s, finite, ≥ 0) is reported as is.
/// The stations are those of the run's own cutting interval.
pub fn stage_metrics(
    samples: &[ErrorSample],
    cycle_time_s: f64,
    params: &MetricsParams,
) -> Result<StageMetrics, MetricsError> {
    stage_metrics_in(samples, cycle_time_s, params, None)
}

/// [`stage_metrics`] with the stations of a common s-range `range_m` (m) shared by every run of a job (module doc:
/// "Common station range"); `None` = the run's own cutting interval. The cord error stays on the run's own
/// cutting interval (Eq. 6).
pub fn stage_metrics_in(
    samples: &[ErrorSample],
    cycle_time_s: f64,
    params: &MetricsParams,
    range_m: Option<(f64, f64)>,
) -> Result<StageMetrics, MetricsError> {
    params.validate()?;
    if !(cycle_time_s.is_finite() && cycle_time_s >= 0.0) {
        return Err(MetricsError::InvalidParameter {
            name: "cycle_time_s",
            value: cycle_time_s,
            reason: "must be finite and >= 0",
        });
    }
    let (a, b) = cutting_interval(samples).ok_or(MetricsError::NoCuttingInterval)?;
    let cord = cord_error(samples)?;
    let st = station_errors_in(samples, params.station_spacing_m, range_m)?;
    let histogram = Histogram::from_values(&st.error_m, params.histogram_bin_m)?;
    Ok(StageMetrics {
        cord_error_um: cord.error_m * 1e6,
        accumulated_error_mm2: st.accumulated_m2() * 1e6,
        rms_error_um: st.rms_m() * 1e6,
        share_below_threshold: st.share_below(params.threshold_m),
        cycle_time_s,
        histogram,
        stations: st.len(),
        t_cut_start_s: samples[a].t,
        t_cut_end_s: samples[b].t,
        gains: None,
        sections: Vec::new(),
        vibration: None,
    })
}

/// Relative gain of a new value over a reference, as in the paper's Table 2: 1 − new/reference (fraction; 0.6925 for
/// 69.25 %). `None` when the reference is not finite and > 0, or the new value is not finite.
pub fn gain(new: f64, reference: f64) -> Option<f64> {
    (new.is_finite() && reference.is_finite() && reference > 0.0).then(|| 1.0 - new / reference)
}

/// Gains of the latest stage (Table 2), as fractions; `None` where a stage needed is missing.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// Cord-error gain of the latest stage (optimised, else compensated) w.r.t. the initial trajectory.
    pub cord_vs_initial: Option<f64>,
    /// Cord-error gain of the optimised stage w.r.t. the compensated trajectory.
    pub cord_vs_compensated: Option<f64>,
    /// Accumulated-error gain of the latest stage (optimised, else compensated) w.r.t. the initial trajectory.
    pub acc_vs_initial: Option<f64>,
    /// Accumulated-error gain of the optimised stage w.r.t. the compensated trajectory.
    pub acc_vs_compensated: Option<f64>,
}

impl Gains {
    /// Gains from the stages that exist. The "latest" stage is `optimised` if present, else `compensated`:
    /// `*_vs_initial` compare it with `initial`; `*_vs_compensated` compare `optimised` with `compensated` and are
    /// `None` until both exist. With all three stages these are exactly the four numbers of Table 2.
    pub fn from_stages(
        initial: Option<&StageMetrics>,
        compensated: Option<&StageMetrics>,
        optimised: Option<&StageMetrics>,
    ) -> Self {
        let latest = optimised.or(compensated);
        let pair = |new: Option<&StageMetrics>,
                    reference: Option<&StageMetrics>,
                    f: fn(&StageMetrics) -> f64| {
            new.zip(reference).and_then(|(n, r)| gain(f(n), f(r)))
        };
        let cord = |m: &StageMetrics| m.cord_error_um;
        let acc = |m: &StageMetrics| m.accumulated_error_mm2;
        Self {
            cord_vs_initial: pair(latest, initial, cord),
            cord_vs_compensated: pair(optimised, compensated, cord),
            acc_vs_initial: pair(latest, initial, acc),
            acc_vs_compensated: pair(optimised, compensated, acc),
        }
    }

    /// Whether no gain could be computed.
    pub fn is_empty(&self) -> bool {
        self.cord_vs_initial.is_none()
            && self.cord_vs_compensated.is_none()
            && self.acc_vs_initial.is_none()
            && self.acc_vs_compensated.is_none()
    }
}
