//! `report.html` on small inputs of its own: self-contained (no script, no external reference), every figure
//! inline as an SVG, balanced tags, the stages, statuses, sections and program lines in their tables.

use optimiser_proc::outputs::report::{line_chart, report_html, toolpath_chart, Figure};

/// Every opened tag of the names checked is closed, in order (a structural well-formedness check).
fn balanced(html: &str, names: &[&str]) {
    for n in names {
        let open =
            html.matches(&format!("<{n}>")).count() + html.matches(&format!("<{n} ")).count();
        let close = html.matches(&format!("</{n}>")).count();
        assert_eq!(open, close, "<{n}> opened {open} times, closed {close}");
    }
}

#[test]
fn report_is_self_contained_with_every_figure_inline() {
    let summary = serde_json::json!({
        "job": "a<b>.toml", "feed_mm_s": 37.5, "dt_s": 1e-4, "threshold_um": 50.0, "station_spacing_mm": 0.1,
        "statuses": {"initial": {"status": "done", "reason": "as given"},
                     "compensated": {"status": "improved", "reason": "3.9 → 0.02 mm²"}},
        "stages": {
            "initial": {"cord_error_um": 94.2, "accumulated_error_mm2": 3.871, "rms_error_um": 74.3,
                        "share_below_threshold": 0.151, "cycle_time_s": 2.52,
                        "sections": [{"lines": [5, 9], "s_mm": [10.0, 80.0], "cord_error_um": 94.2,
                                      "accumulated_error_mm2": 3.871}]},
            "compensated": {"cord_error_um": 12.6, "accumulated_error_mm2": 0.019, "rms_error_um": 5.2,
                            "share_below_threshold": 1.0, "cycle_time_s": 2.52, "sections": []}
        },
        "gains": {"cord_vs_initial": 0.866}
    });
    let pts: Vec<(f64, f64)> = (0..100)
        .map(|i| (i as f64 * 0.01, (i as f64 * 0.1).sin()))
        .collect();
    let figures = vec![
        Figure {
            title: "plotters figure".into(),
            svg: "<?xml version=\"1.0\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\"><rect/></svg>"
                .into(),
        },
        Figure {
            title: "force".into(),
            svg: line_chart("t (s)", "f (N)", &[("fy_n", "#f00", pts.clone())]),
        },
        Figure {
            title: "xy".into(),
            svg: toolpath_chart(&[(0.0, 0.0, 10.0), (1.0, 2.0, 60.0)], 60.0),
        },
    ];
    let html = report_html(&summary, &[(7, Some(50), 10.0, 30.0, 42.0)], &figures);
    assert!(html.starts_with("<!DOCTYPE html>"));
    balanced(
        &html,
        &[
            "html",
            "head",
            "body",
            "table",
            "tr",
            "td",
            "th",
            "figure",
            "figcaption",
            "svg",
            "h1",
            "h2",
            "p",
        ],
    );
    assert_eq!(html.matches("<svg").count(), 3, "every figure inline");
    assert!(!html.contains("<?xml"), "prolog stripped");
    for bad in ["<script", "src=", "href=", "<img", "<link"] {
        assert!(!html.contains(bad), "self-contained: {bad}");
    }
    // Only the SVG namespace may name a URL.
    assert_eq!(
        html.matches("http").count(),
        html.matches("http://www.w3.org/2000/svg").count()
    );
    assert!(html.contains("a&lt;b&gt;.toml"), "escaped job name");
    for t in [
        "94.2",
        "3.87100",
        "15.1",
        "improved",
        "3.9 → 0.02 mm²",
        "5–9",
        "10.0–80.0",
        "<td>50</td>",
        "42.0",
    ] {
        assert!(html.contains(t), "{t} in the report");
    }
}

#[test]
fn spindle_series_plotted_figures_and_sparse_series() {
    use nalgebra::Vector3;
    use optimiser_proc::outputs::report::{spindle_series, PLOTTED};
    use optimiser_proc::record::StepRecord;
    // The spindle load series are the records' torque and power against time.
    let recs: Vec<StepRecord> = (0..5)
        .map(|k| StepRecord {
            t: k as f64 * 1e-4,
            s: 0.0,
            feed: 0.0375,
            nominal: Vector3::zeros(),
            commanded: Vector3::zeros(),
            actual: Vector3::zeros(),
            force: Vector3::zeros(),
            in_cut: true,
            max_chip: 0.0,
            removed_volume: 0.0,
            spindle_torque: 0.3 * k as f64,
            spindle_power: 0.3 * k as f64 * 1178.1,
        })
        .collect();
    let [torque, power] = spindle_series(&recs);
    assert_eq!(torque[3], (recs[3].t, recs[3].spindle_torque));
    assert_eq!(power[4], (recs[4].t, recs[4].spindle_power));
    assert_eq!((torque.len(), power.len()), (5, 5));
    // The report inlines the spindle figures beside the error, distribution and speed figures, each once.
    let stems: Vec<&str> = PLOTTED.iter().map(|p| p.0).collect();
    for s in [
        "error_along_s",
        "error_distribution",
        "speed_profile",
        "spindle_torque",
        "spindle_power",
    ] {
        assert_eq!(stems.iter().filter(|x| **x == s).count(), 1, "{s}");
    }
    // A series of one value (one program line) is drawn as a marker in the middle of the chart; an empty chart
    // keeps finite axis labels.
    let one = line_chart(
        "program line",
        "max |e| (µm)",
        &[("e", "#d62728", vec![(7.0, 9.2)])],
    );
    assert!(
        one.contains("<circle cx=\"380.0\" cy=\"160.0\" r=\"5\""),
        "{one}"
    );
    let none = line_chart("x", "y", &[("e", "#d62728", vec![])]);
    assert!(
        !none.contains("<circle") && !none.contains("e308"),
        "{none}"
    );
    assert!(
        none.contains(">0.000<") && none.contains(">1.000<"),
        "{none}"
    );
}
