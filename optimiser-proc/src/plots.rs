//! Result figures of the paper's section 3, drawn with plotters as SVG and PNG: the TCP error ‖e‖ along the path
//! for several trajectories with the 50 µm threshold (Fig. 3 and Fig. 4b), the distribution of the error in 50 µm
//! groups with the cumulative share of the path below each group edge (Fig. 5), the feed profile along the path
//! (Fig. 4a), and (issue 14) the spindle torque and power over time: τ = −M·z_tcp, the milling moment about the TCP
//! along the tool axis, and P = τ·Ω (Altintas, *Manufacturing Automation*, §2.2: T_c = R·ΣF_t, P_c = T_c·Ω).
//!
//! Inputs are SI (m, m/s); the axes are drawn in mm, µm and mm/s. Each function writes `<stem>.svg` and
//! `<stem>.png` (creating the parent folder) and returns their paths. Text is laid out with the system's sans-serif
//! font through plotters' default `ttf` feature (font-kit + fontconfig; the machine image ships DejaVu); a missing
//! font is reported as [`PlotError::Draw`], never a panic.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::metrics::Histogram;

/// Errors of the figure writers.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The output folder could not be created.
    #[error("cannot create folder for {path}: {source}")]
    Io {
        /// File that was to be written.
        path: PathBuf,
        /// Cause.
        #[source]
        source: std::io::Error,
    },
    /// plotters failed while drawing or encoding (missing font, unwritable file, …).
    #[error("cannot draw {path}: {message}")]
    Draw {
        /// File being written.
        path: PathBuf,
        /// plotters' message.
        message: String,
    },
    /// The data cannot be plotted (no point, non-finite value, mismatched histograms).
    #[error("cannot plot {path}: {message}")]
    InvalidInput {
        /// Figure stem.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// The two files written for one figure.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlotFiles {
    /// `<stem>.svg`.
    pub svg: PathBuf,
    /// `<stem>.png`.
    pub png: PathBuf,
}

const SIZE: (u32, u32) = (1200, 700);
const SIZE_WIDE: (u32, u32) = (1600, 700);
const FONT: &str = "sans-serif";
/// Series colours (colour-blind friendly, after Okabe & Ito).
const PALETTE: [RGBColor; 6] = [
    RGBColor(213, 94, 0),
    RGBColor(0, 114, 178),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];

fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// ‖e‖ along the path for several trajectories (Fig. 3 / Fig. 4b analogue): `series` holds (label, points) with
/// points (s in m, ‖e‖ in m); drawn as s in mm vs ‖e‖ in µm, with a dashed line at `threshold_m` (m).
pub fn plot_error_along_s(
    path_stem: &Path,
    series: &[(&str, &[(f64, f64)])],
    threshold_m: f64,
) -> Result<PlotFiles, PlotError> {
    if !threshold_m.is_finite() || threshold_m < 0.0 {
        return Err(invalid(
            path_stem,
            format!("threshold {threshold_m} m must be finite and >= 0"),
        ));
    }
    let chart = LineChart {
        title: "TCP error along the path",
        x_desc: "s (mm)",
        y_desc: "‖e‖ (µm)",
        series: convert_series(path_stem, series, 1e3, 1e6)?,
        hline: Some((
            threshold_m * 1e6,
            format!("threshold {:.0} µm", threshold_m * 1e6),
        )),
    };
    render(path_stem, SIZE, &chart)
}

/// Feed along the path (Fig. 4a analogue): `series` holds (label, points) with points (s in m, feed in m/s); drawn as
/// s in mm vs feed in mm/s.
pub fn plot_speed_profile(
    path_stem: &Path,
    series: &[(&str, &[(f64, f64)])],
) -> Result<PlotFiles, PlotError> {
    let chart = LineChart {
        title: "Feed profile along the path",
        x_desc: "s (mm)",
        y_desc: "feed (mm/s)",
        series: convert_series(path_stem, series, 1e3, 1e3)?,
        hline: None,
    };
    render(path_stem, SIZE, &chart)
}

/// Spindle torque over time (issue 14): `series` holds (label, points) with points (t in s, torque in N·m) — the
/// cutting torque about the tool axis, −M·z_tcp of the milling moment, positive while cutting; drawn as is.
pub fn plot_spindle_torque(
    path_stem: &Path,
    series: &[(&str, &[(f64, f64)])],
) -> Result<PlotFiles, PlotError> {
    let chart = LineChart {
        title: "Spindle torque over time",
        x_desc: "t (s)",
        y_desc: "torque (N·m)",
        series: convert_series(path_stem, series, 1.0, 1.0)?,
        hline: None,
    };
    render(path_stem, SIZE, &chart)
}

/// Spindle power over time (issue 14): `series` holds (label, points) with points (t in s, power in W) — torque
/// × spindle angular speed, the power the cut takes from the spindle; drawn in W.
pub fn plot_spindle_power(
    path_stem: &Path,
    series: &[(&str, &[(f64, f64)])],
) -> Result<PlotFiles, PlotError> {
    let chart = LineChart {
        title: "Spindle power over time",
        x_desc: "t (s)",
        y_desc: "power (W)",
        series: convert_series(path_stem, series, 1.0, 1.0)?,
        hline: None,
    };
    render(path_stem, SIZE, &chart)
}

/// The spindle torque and the spindle power of a run over time: (t s, τ N·m) and (t s, P W) points.
pub type SpindleSeries = [Vec<(f64, f64)>; 2];

/// The spindle torque and power over time of one run, read back from its run CSV (at most `max_rows` rows,
/// [`crate::record::read_run_columns`]) and reduced to at most `max_points` points each by the minimum and the
/// maximum of each of `max_points / 2` equal groups of rows ([`min_max`]), so the tooth-by-tooth peaks stay in
/// the figure (a plain every-k-th decimation aliases the tooth frequency). A CSV that cannot be read is
/// [`PlotError::InvalidInput`] at its file and line.
pub fn read_spindle_series(
    csv: &Path,
    max_rows: usize,
    max_points: usize,
) -> Result<SpindleSeries, PlotError> {
    let cols = crate::record::read_run_columns(
        csv,
        &["t_s", "spindle_torque_nm", "spindle_power_w"],
        max_rows,
    )
    .map_err(|message| PlotError::InvalidInput {
        path: csv.to_path_buf(),
        message,
    })?;
    let series = |j: usize| -> Vec<(f64, f64)> {
        let pts: Vec<(f64, f64)> = cols[0]
            .iter()
            .copied()
            .zip(cols[j].iter().copied())
            .collect();
        min_max(&pts, max_points)
    };
    Ok([series(1), series(2)])
}

/// `spindle_torque.{svg,png}` ([`plot_spindle_torque`]) and `spindle_power.{svg,png}` ([`plot_spindle_power`])
/// in `dir`, from each stage's (name, [torque, power]) series ([`read_spindle_series`]).
pub fn plot_spindle_series(
    dir: &Path,
    runs: &[(&str, &SpindleSeries)],
) -> Result<[PlotFiles; 2], PlotError> {
    let t: Vec<(&str, &[(f64, f64)])> = runs.iter().map(|(n, v)| (*n, v[0].as_slice())).collect();
    let p: Vec<(&str, &[(f64, f64)])> = runs.iter().map(|(n, v)| (*n, v[1].as_slice())).collect();
    Ok([
        plot_spindle_torque(&dir.join("spindle_torque"), &t)?,
        plot_spindle_power(&dir.join("spindle_power"), &p)?,
    ])
}

/// Spindle torque and power over time of each stage's run, read back from the stages' run CSVs (`runs`: stage
/// name and run CSV path; [`read_spindle_series`] with `max_rows` and `max_points`), drawn by
/// [`plot_spindle_series`].
pub fn plot_spindle_load(
    dir: &Path,
    runs: &[(&str, &Path)],
    max_rows: usize,
    max_points: usize,
) -> Result<[PlotFiles; 2], PlotError> {
    let series = runs
        .iter()
        .map(|(n, csv)| Ok((*n, read_spindle_series(csv, max_rows, max_points)?)))
        .collect::<Result<Vec<_>, PlotError>>()?;
    let refs: Vec<(&str, &SpindleSeries)> = series.iter().map(|(n, v)| (*n, v)).collect();
    plot_spindle_series(dir, &refs)
}

/// At most `max_points` points of a time series (x ascending): the minimum and the maximum of each of
/// `max_points / 2` equal groups of points, in time order within each group (all points when there are few).
pub fn min_max(pts: &[(f64, f64)], max_points: usize) -> Vec<(f64, f64)> {
    let groups = (max_points / 2).max(1);
    if pts.len() <= max_points.max(2) {
        return pts.to_vec();
    }
    let size = pts.len().div_ceil(groups);
    let mut out = Vec::with_capacity(2 * groups);
    for g in pts.chunks(size) {
        let lo = g
            .iter()
            .copied()
            .fold(g[0], |a, b| if b.1 < a.1 { b } else { a });
        let hi = g
            .iter()
            .copied()
            .fold(g[0], |a, b| if b.1 > a.1 { b } else { a });
        if lo.0 <= hi.0 {
            out.extend([lo, hi]);
        } else {
            out.extend([hi, lo]);
        }
    }
    out
}

/// Distribution of the error (Fig. 5 analogue): left, the cumulative share of the path below each bin edge; right,
/// grouped bars of the share per bin, one bar per stage. All histograms must have the same bin width; shorter ones
/// are padded with empty bins.
pub fn plot_distribution(
    path_stem: &Path,
    stages: &[(&str, &Histogram)],
) -> Result<PlotFiles, PlotError> {
    let first = stages
        .first()
        .ok_or_else(|| invalid(path_stem, "no stage to plot".into()))?;
    let width = first.1.bin_width_um;
    if !(width.is_finite() && width > 0.0) {
        return Err(invalid(
            path_stem,
            format!("bin width {width} µm must be finite and > 0"),
        ));
    }
    let mut bins = 0;
    for (label, h) in stages {
        if (h.bin_width_um - width).abs() > 1e-9 * width {
            return Err(invalid(
                path_stem,
                format!(
                    "stage {label}: bin width {} µm differs from {width} µm",
                    h.bin_width_um
                ),
            ));
        }
        if h.fractions.iter().any(|f| !f.is_finite()) {
            return Err(invalid(
                path_stem,
                format!("stage {label}: non-finite fraction"),
            ));
        }
        bins = bins.max(h.fractions.len());
    }
    if bins == 0 {
        return Err(invalid(path_stem, "histograms have no bin".into()));
    }
    let fig = Distribution {
        width_um: width,
        bins,
        stages: stages
            .iter()
            .map(|(l, h)| {
                let mut f: Vec<f64> = h.fractions.iter().map(|x| x * 100.0).collect();
                f.resize(bins, 0.0);
                ((*l).to_owned(), f)
            })
            .collect(),
    };
    render(path_stem, SIZE_WIDE, &fig)
}

fn invalid(path: &Path, message: String) -> PlotError {
    PlotError::InvalidInput {
        path: path.to_owned(),
        message,
    }
}

type Series = Vec<(String, Vec<(f64, f64)>)>;

fn convert_series(
    stem: &Path,
    series: &[(&str, &[(f64, f64)])],
    sx: f64,
    sy: f64,
) -> Result<Series, PlotError> {
    if series.iter().all(|(_, p)| p.is_empty()) {
        return Err(invalid(stem, "no data point to plot".into()));
    }
    series
        .iter()
        .map(|(label, pts)| {
            if let Some(p) = pts.iter().find(|(x, y)| !x.is_finite() || !y.is_finite()) {
                return Err(invalid(
                    stem,
                    format!("series {label}: non-finite point {p:?}"),
                ));
            }
            Ok((
                (*label).to_owned(),
                pts.iter().map(|(x, y)| (x * sx, y * sy)).collect(),
            ))
        })
        .collect()
}

/// A figure that can be drawn on any plotters backend.
trait Figure {
    /// Draw on `root`; `line` is the stroke width (px) of the data lines.
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        line: u32,
    ) -> Result<(), String>;
}

/// Stroke width of data lines in the SVG (the viewer joins wide polylines properly).
const LINE_SVG: u32 = 2;
/// Stroke width of data lines in the PNG: plotters' bitmap rasteriser turns wider polylines into polygons whose
/// inner joins spike far off the curve wherever the path doubles back within a pixel (steep transients), so the
/// bitmap uses 1 px lines, which are rasterised segment by segment.
const LINE_PNG: u32 = 1;

/// Tick label: at most three decimals, trailing zeros removed ("300", "2.5").
fn tick(v: &f64) -> String {
    let t = format!("{v:.3}");
    let t = t.trim_end_matches('0').trim_end_matches('.');
    if t == "-0" {
        "0".to_owned()
    } else {
        t.to_owned()
    }
}

fn with_ext(stem: &Path, ext: &str) -> PathBuf {
    let mut s: OsString = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

fn render<F: Figure>(stem: &Path, size: (u32, u32), fig: &F) -> Result<PlotFiles, PlotError> {
    let files = PlotFiles {
        svg: with_ext(stem, "svg"),
        png: with_ext(stem, "png"),
    };
    if let Some(dir) = stem.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
            path: files.svg.clone(),
            source,
        })?;
    }
    let draw_err = |path: &Path, message: String| PlotError::Draw {
        path: path.to_owned(),
        message,
    };
    {
        let root = SVGBackend::new(&files.svg, size).into_drawing_area();
        fig.draw(&root, LINE_SVG)
            .map_err(|m| draw_err(&files.svg, m))?;
        root.present()
            .map_err(|e| draw_err(&files.svg, e.to_string()))?;
    }
    {
        let root = BitMapBackend::new(&files.png, size).into_drawing_area();
        fig.draw(&root, LINE_PNG)
            .map_err(|m| draw_err(&files.png, m))?;
        root.present()
            .map_err(|e| draw_err(&files.png, e.to_string()))?;
    }
    Ok(files)
}

/// Range of values with a margin; a degenerate range is widened so that the axis stays drawable.
fn padded(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    let span = hi - lo;
    if span > 0.0 {
        (lo - frac * span, hi + frac * span)
    } else {
        let d = if lo.abs() > 0.0 { 0.05 * lo.abs() } else { 1.0 };
        (lo - d, hi + d)
    }
}

struct LineChart {
    title: &'static str,
    x_desc: &'static str,
    y_desc: &'static str,
    series: Series,
    /// Horizontal reference line (y in plot units, label).
    hline: Option<(f64, String)>,
}

impl Figure for LineChart {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        line: u32,
    ) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let pts = || self.series.iter().flat_map(|(_, p)| p.iter());
        let (x0, x1) = pts().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
        let mut y1 = pts().fold(f64::NEG_INFINITY, |a, p| a.max(p.1));
        let mut y0 = pts().fold(f64::INFINITY, |a, p| a.min(p.1)).min(0.0);
        if let Some((h, _)) = &self.hline {
            y1 = y1.max(*h);
            y0 = y0.min(*h);
        }
        let (x0, x1) = padded(x0, x1, 0.0);
        // Head room above the data for the legend box.
        let (_, y1) = padded(y0, y1, 0.25);

        let mut chart = ChartBuilder::on(root)
            .caption(self.title, (FONT, 30))
            .margin(20)
            .x_label_area_size(55)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(self.x_desc)
            .y_desc(self.y_desc)
            .label_style((FONT, 18))
            .axis_desc_style((FONT, 22))
            .light_line_style(RGBColor(235, 235, 235))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .draw()
            .map_err(e)?;
        for (i, (label, p)) in self.series.iter().enumerate() {
            let c = colour(i);
            chart
                .draw_series(LineSeries::new(p.iter().copied(), c.stroke_width(line)))
                .map_err(e)?
                .label(label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(3))
                });
            if p.len() == 1 {
                // A lone point draws no line: mark it.
                chart
                    .draw_series(p.iter().map(|&q| Circle::new(q, 5, c.filled())))
                    .map_err(e)?;
            }
        }
        if let Some((h, label)) = &self.hline {
            let style = BLACK.stroke_width(2);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(x0, *h), (x1, *h)],
                    10,
                    6,
                    style,
                ))
                .map_err(e)?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FONT, 20))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;
        Ok(())
    }
}

struct Distribution {
    width_um: f64,
    bins: usize,
    /// (label, share per bin in %).
    stages: Vec<(String, Vec<f64>)>,
}

impl Figure for Distribution {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        line: u32,
    ) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let (left, right) = root.split_horizontally(root.dim_in_pixel().0 / 2);
        let w = self.width_um;
        let x_max = self.bins as f64 * w;

        // (a) cumulative share below each bin edge.
        let mut chart = ChartBuilder::on(&left)
            .caption("(a) share of the path below ‖e‖", (FONT, 26))
            .margin(20)
            .x_label_area_size(55)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..x_max, 0.0..105.0)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("‖e‖ (µm)")
            .y_desc("share below (%)")
            .label_style((FONT, 18))
            .axis_desc_style((FONT, 22))
            .light_line_style(RGBColor(235, 235, 235))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .draw()
            .map_err(e)?;
        for (i, (label, f)) in self.stages.iter().enumerate() {
            let c = colour(i);
            let mut acc = 0.0;
            let cum: Vec<(f64, f64)> = std::iter::once((0.0, 0.0))
                .chain(f.iter().enumerate().map(|(j, v)| {
                    acc += v;
                    ((j + 1) as f64 * w, acc)
                }))
                .collect();
            chart
                .draw_series(LineSeries::new(cum.iter().copied(), c.stroke_width(line)))
                .map_err(e)?
                .label(label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(3))
                });
            chart
                .draw_series(cum.iter().map(|&p| Circle::new(p, 4, c.filled())))
                .map_err(e)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .label_font((FONT, 20))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;

        // (b) share per bin, grouped bars.
        let y_max = self
            .stages
            .iter()
            .flat_map(|(_, f)| f.iter().copied())
            .fold(0.0, f64::max)
            .max(1.0)
            * 1.25;
        let mut chart = ChartBuilder::on(&right)
            .caption(format!("(b) distribution in {w:.0} µm groups"), (FONT, 26))
            .margin(20)
            .x_label_area_size(55)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("‖e‖ (µm)")
            .y_desc("share of the path (%)")
            .label_style((FONT, 18))
            .axis_desc_style((FONT, 22))
            .light_line_style(RGBColor(235, 235, 235))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .draw()
            .map_err(e)?;
        let n = self.stages.len() as f64;
        let bar = 0.8 * w / n;
        for (i, (label, f)) in self.stages.iter().enumerate() {
            let c = colour(i);
            let bars = f.iter().enumerate().map(move |(j, v)| {
                let x = j as f64 * w + 0.1 * w + i as f64 * bar;
                Rectangle::new([(x, 0.0), (x + bar, *v)], c.filled())
            });
            chart
                .draw_series(bars)
                .map_err(e)?
                .label(label.as_str())
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 16, y + 6)], c.filled()));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FONT, 20))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;
        Ok(())
    }
}
