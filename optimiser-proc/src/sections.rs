//! Cutting sections of a whole program: where the error indices (paper Eqs. 6–7), the path compensation and the
//! troubled areas of the feedrate stage are taken — where the tool machines, never over the air moves.
//!
//! A program is one path from its first feed move to its last one, rapids included
//! ([`trajectory::Path::feed_runs`]: the maximal runs of feed blocks, the machining passes). Each pass gives at
//! most one [`CutSection`]:
//! - its `run` is the pass's s-range (the samples the section's cutting interval and cord error are taken on);
//! - its `stations` range (Eq. 7) is the pass clipped to the nominal engagement that the cutter reported
//!   ([s_in, s_out] of the nominal tool meeting the stock, common to every run of the job so that the gains of
//!   Table 2 compare the same stations); without a report, the pass's own cutting interval in each run;
//! - in a program of several passes, the stations are further narrowed to the s-range where the INITIAL run
//!   actually cut inside the pass (its first and last in-cut samples): the nominal engagement is taken against
//!   the initial stock, while the dexel stock of the simulation carries over from pass to pass, so a pass over
//!   material that an earlier pass removed is in the air. A pass where the initial run never cut is no section
//!   (it is listed as an air pass in the summary). The narrowing is fixed once, from the initial run.
//!
//! A single-pass job (the paper's case) has one section: its stations are the nominal engagement exactly, as
//! before sections existed.
//!
//! The indices of a set of sections ([`section_metrics`]): per section, the cord error on the section's own
//! cutting interval (first to last in-cut sample inside the pass) and the stations of its range; for the whole
//! program, the cord error is the largest of the sections', the accumulated error the sum over all their
//! stations, the RMS, share below the threshold and histogram over all their stations together.

use serde::{Deserialize, Serialize};
use trajectory::{Path, Program};

use crate::metrics::{
    cord_error, cutting_interval, station_errors_in, ErrorSample, Histogram, MetricsError,
    MetricsParams, StageMetrics, StationErrors,
};

/// One machining pass with material to cut.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CutSection {
    /// s-range of the pass (m).
    pub run: (f64, f64),
    /// s-range of the stations of Eq. 7 (m); `None` = each run's own cutting interval inside the pass.
    pub stations: Option<(f64, f64)>,
    /// Program lines of the pass's first and last blocks (1-based; the point index for a straight job).
    pub lines: (usize, usize),
    /// Sequence numbers (N words) of the pass's first and last blocks, where the program numbers them.
    pub n: [Option<u32>; 2],
}

/// The passes of `path` as sections, before any run: each pass clipped to `engagement` (the cutter's nominal
/// [s_in, s_out], m) when given; passes outside the engagement are left out. The lines are the program lines of
/// the pass's blocks, with their N numbers when `program` (the G-code the path was built from) has them.
pub fn nominal_sections(
    path: &Path,
    engagement: Option<(f64, f64)>,
    program: Option<&Program>,
) -> Vec<CutSection> {
    let spans = path.block_spans();
    let n_of = |line: usize| program.and_then(|p| p.sequence_number(line));
    path.feed_runs()
        .iter()
        .filter_map(|r| {
            let lines = (spans[r.first_block].line, spans[r.last_block].line);
            let n = [n_of(lines.0), n_of(lines.1)];
            let stations = match engagement {
                Some((a, b)) => {
                    let (lo, hi) = (a.max(r.s_start), b.min(r.s_end));
                    if lo > hi {
                        return None;
                    }
                    Some((lo, hi))
                }
                None => None,
            };
            Some(CutSection {
                run: (r.s_start, r.s_end),
                stations,
                lines,
                n,
            })
        })
        .collect()
}

/// The samples of `samples` whose s lies in [a, b] (m): a contiguous slice, s never decreasing along a run.
fn slice_in(samples: &[ErrorSample], (a, b): (f64, f64)) -> &[ErrorSample] {
    let i = samples.partition_point(|x| x.s < a);
    let j = samples.partition_point(|x| x.s <= b);
    &samples[i..j.max(i)]
}

/// Narrow the sections of a program of several passes to where the initial run cut (module doc); a single
/// section is returned as is. Gives the kept sections and the passes without any in-cut sample (air passes).
pub fn narrow_to_cut(
    sections: &[CutSection],
    initial: &[ErrorSample],
) -> (Vec<CutSection>, Vec<CutSection>) {
    if sections.len() < 2 {
        return (sections.to_vec(), Vec::new());
    }
    let (mut kept, mut air) = (Vec::new(), Vec::new());
    for sec in sections {
        let part = slice_in(initial, sec.run);
        match cutting_interval(part) {
            Some((a, b)) => {
                let (ca, cb) = (part[a].s, part[b].s);
                let stations = match sec.stations {
                    Some((lo, hi)) => (lo.max(ca), hi.min(cb)),
                    None => (ca, cb),
                };
                if stations.0 < stations.1 {
                    kept.push(CutSection {
                        stations: Some(stations),
                        ..*sec
                    });
                } else {
                    air.push(*sec);
                }
            }
            None => air.push(*sec),
        }
    }
    (kept, air)
}

/// The indices of one section in a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SectionMetrics {
    /// Program lines of the pass (first, last).
    pub lines: [usize; 2],
    /// N numbers of the pass's first and last blocks (`null` for a block without one); absent when the program
    /// numbers neither.
    #[serde(default, skip_serializing_if = "no_numbers")]
    pub n: [Option<u32>; 2],
    /// s-range of the stations (mm).
    pub s_mm: [f64; 2],
    /// Cord error on the section's cutting interval (µm).
    pub cord_error_um: f64,
    /// Accumulated error over the section's stations (mm²).
    pub accumulated_error_mm2: f64,
    /// Number of stations.
    pub stations: usize,
}

fn no_numbers(n: &[Option<u32>; 2]) -> bool {
    n.iter().all(Option::is_none)
}

/// The whole-program [`StageMetrics`] of a run over `sections` (module doc), with each section's figures.
/// `sections = None`: the run's own cutting interval, as [`crate::metrics::stage_metrics`].
pub fn section_metrics(
    samples: &[ErrorSample],
    cycle_time_s: f64,
    params: &MetricsParams,
    sections: Option<&[CutSection]>,
) -> Result<StageMetrics, MetricsError> {
    let Some(sections) = sections.filter(|s| !s.is_empty()) else {
        return crate::metrics::stage_metrics(samples, cycle_time_s, params);
    };
    params.validate()?;
    if !(cycle_time_s.is_finite() && cycle_time_s >= 0.0) {
        return Err(MetricsError::InvalidParameter {
            name: "cycle_time_s",
            value: cycle_time_s,
            reason: "must be finite and >= 0",
        });
    }
    let mut all = StationErrors {
        spacing_m: params.station_spacing_m,
        s_m: Vec::new(),
        error_m: Vec::new(),
    };
    let mut per = Vec::with_capacity(sections.len());
    let mut cord: f64 = 0.0;
    let (mut t0, mut t1) = (f64::INFINITY, f64::NEG_INFINITY);
    for sec in sections {
        let part = slice_in(samples, sec.run);
        // A pass that did not cut in this run: its stations are still the error of the path there.
        let (c, stations) = match cutting_interval(part) {
            Some((a, b)) => {
                t0 = t0.min(part[a].t);
                t1 = t1.max(part[b].t);
                (cord_error(part)?.error_m, sec.stations)
            }
            None => (0.0, sec.stations.or(Some(sec.run))),
        };
        cord = cord.max(c);
        let st = station_errors_in(part, params.station_spacing_m, stations)?;
        per.push(SectionMetrics {
            lines: [sec.lines.0, sec.lines.1],
            n: sec.n,
            s_mm: [st.s_m[0] * 1e3, st.s_m[st.len() - 1] * 1e3],
            cord_error_um: c * 1e6,
            accumulated_error_mm2: st.accumulated_m2() * 1e6,
            stations: st.len(),
        });
        all.s_m.extend(st.s_m);
        all.error_m.extend(st.error_m);
    }
    if !t0.is_finite() {
        return Err(MetricsError::NoCuttingInterval);
    }
    let histogram = Histogram::from_values(&all.error_m, params.histogram_bin_m)?;
    Ok(StageMetrics {
        cord_error_um: cord * 1e6,
        accumulated_error_mm2: all.accumulated_m2() * 1e6,
        rms_error_um: all.rms_m() * 1e6,
        share_below_threshold: all.share_below(params.threshold_m),
        cycle_time_s,
        histogram,
        stations: all.len(),
        t_cut_start_s: t0,
        t_cut_end_s: t1,
        gains: None,
        sections: per,
        vibration: None,
    })
}

/// The station errors (m) of Eq. 7 that a run whose first steps are `samples` has already passed, in the order
/// [`section_metrics`] sums them: a prefix of the run's final station list whatever its later steps. Each
/// station interpolates the two samples around it in s, so a station before the last sample's s keeps its value;
/// a pass not yet begun, or not yet cut, contributes nothing.
pub fn passed_stations(
    samples: &[ErrorSample],
    params: &MetricsParams,
    sections: Option<&[CutSection]>,
) -> Vec<f64> {
    let mut all: Vec<f64> = Vec::new();
    let Some(last) = samples.last() else {
        return all;
    };
    let spacing = params.station_spacing_m;
    // The stations strictly before `end` (the last sample's s): the last one may sit within rounding of the
    // last sample, clamped onto it, and move when the next samples come.
    let before = |st: crate::metrics::StationErrors, end: f64| {
        st.s_m
            .into_iter()
            .zip(st.error_m)
            .take_while(move |(s, _)| *s < end)
            .map(|(_, e)| e)
    };
    let Some(sections) = sections.filter(|s| !s.is_empty()) else {
        if let (Some((_, b)), Ok(st)) = (
            cutting_interval(samples),
            station_errors_in(samples, spacing, None),
        ) {
            all.extend(before(st, samples[b].s));
        }
        return all;
    };
    for sec in sections {
        let part = slice_in(samples, sec.run);
        if part.is_empty() {
            break;
        }
        let done = last.s > sec.run.1;
        let stations = match cutting_interval(part) {
            Some(_) => sec.stations,
            None if done => sec.stations.or(Some(sec.run)),
            None => break,
        };
        if let Ok(st) = station_errors_in(part, spacing, stations) {
            if done {
                all.extend(st.error_m);
            } else {
                all.extend(before(st, last.s));
            }
        }
        if !done {
            break;
        }
    }
    all
}

/// A lower bound (mm²) of the accumulated error (Eq. 7) that [`section_metrics`] will give a run whose first
/// steps are `samples`, whatever its later steps: the sum over its [`passed_stations`]. They are summed in the
/// order [`section_metrics`] sums the whole list and every term is ≥ 0, so the partial sum never exceeds the full
/// one, in floating point too. Lets a line search stop a run that can no longer beat the best one
/// ([`crate::workflow`]).
pub fn accumulated_lower_bound(
    samples: &[ErrorSample],
    params: &MetricsParams,
    sections: Option<&[CutSection]>,
) -> f64 {
    passed_stations(samples, params, sections)
        .iter()
        .map(|e| e * e)
        .sum::<f64>()
        * 1e6
}
