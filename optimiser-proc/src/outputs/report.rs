//! `report.html`: one self-contained page of a run for the engineer (issue 14) — no script, no network, every
//! figure inline as SVG: the job, the stages table (the paper's Table 2 figures and gains), what each stage did
//! or why it did nothing, the per-section table with its program lines, the error per program line, and the
//! figures: error along s, error distribution, speed profile, spindle torque and power over time (the plotters
//! figures of [`crate::plots`] listed in [`PLOTTED`], inlined; torque τ = −M·z_tcp and power τ·Ω per step:
//! [`spindle_series`]), milling force over time, toolpath in XY coloured by the error (drawn here). Every
//! figure is scaled to the page width (`figure svg {max-width: 100%}`); a sparse series (≤ 100 points) is
//! drawn with a marker at each point, so a single value still shows.

use std::fmt::Write;

use serde_json::Value;

use crate::record::StepRecord;

/// The plotters figures of the results folder ([`crate::plots`], `<stem>.svg` beside `<stem>.png`) the report
/// inlines, in this order: (file stem, caption).
pub const PLOTTED: [(&str, &str); 5] = [
    ("error_along_s", "Error along s (every stage)"),
    ("error_distribution", "Error distribution"),
    ("speed_profile", "Speed profile"),
    ("spindle_torque", "Spindle torque over time (every stage)"),
    ("spindle_power", "Spindle power over time (every stage)"),
];

/// The spindle load of a run's records over time, for [`crate::plots::plot_spindle_torque`] and
/// [`crate::plots::plot_spindle_power`]: (t s, torque N·m) and (t s, power W) of every record
/// ([`StepRecord::spindle_torque`]: −M·z_tcp, positive while cutting; power = torque × spindle speed).
pub fn spindle_series(recs: &[StepRecord]) -> [Vec<(f64, f64)>; 2] {
    [
        recs.iter().map(|r| (r.t, r.spindle_torque)).collect(),
        recs.iter().map(|r| (r.t, r.spindle_power)).collect(),
    ]
}

/// One figure: title and SVG text.
pub struct Figure {
    pub title: String,
    pub svg: String,
}

/// A named series of a line chart: name, colour, (x, y) points.
pub type Series<'a> = (&'a str, &'a str, Vec<(f64, f64)>);

/// One program line of the report: line, N number, s range (mm), largest in-cut |e| (µm).
pub type LineRow = (usize, Option<u32>, f64, f64, f64);

/// Escape text for HTML.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// An SVG without its XML prolog (to inline it).
pub fn inline_svg(svg: &str) -> String {
    match svg.find("<svg") {
        Some(i) => svg[i..].to_string(),
        None => svg.to_string(),
    }
}

fn num(v: &Value, ptr: &str, digits: usize) -> String {
    v.pointer(ptr)
        .and_then(Value::as_f64)
        .map_or("–".into(), |x| format!("{x:.digits$}"))
}

/// Series on common axes: a line chart (width × height px) of `(x, y)` series with their names and colours.
pub fn line_chart(title_x: &str, title_y: &str, series: &[Series]) -> String {
    let (w, h, m) = (760.0, 320.0, 50.0);
    let pts = series.iter().flat_map(|s| s.2.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    // A single value is drawn in the middle of a unit range.
    if x1 <= x0 {
        (x0, x1) = (x0 - 0.5, x0 + 0.5);
    }
    if y1 <= y0 {
        (y0, y1) = (y0 - 0.5, y0 + 0.5);
    }
    let sx = |x: f64| m + (x - x0) / (x1 - x0) * (w - 2.0 * m);
    let sy = |y: f64| h - m - (y - y0) / (y1 - y0) * (h - 2.0 * m);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">\
         <rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\
         <rect x=\"{m}\" y=\"{m}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#888\"/>",
        w - 2.0 * m,
        h - 2.0 * m
    );
    let _ = write!(
        s,
        "<text x=\"{}\" y=\"{}\" font-size=\"12\" text-anchor=\"middle\">{}</text>\
         <text x=\"12\" y=\"{}\" font-size=\"12\" transform=\"rotate(-90 12 {})\" text-anchor=\"middle\">{}</text>\
         <text x=\"{m}\" y=\"{}\" font-size=\"10\">{x0:.3}</text><text x=\"{}\" y=\"{}\" font-size=\"10\" text-anchor=\"end\">{x1:.3}</text>\
         <text x=\"{}\" y=\"{}\" font-size=\"10\" text-anchor=\"end\">{y0:.3}</text><text x=\"{}\" y=\"{}\" font-size=\"10\" text-anchor=\"end\">{y1:.3}</text>",
        w / 2.0,
        h - 10.0,
        esc(title_x),
        h / 2.0,
        h / 2.0,
        esc(title_y),
        h - m + 14.0,
        w - m,
        h - m + 14.0,
        m - 4.0,
        h - m,
        m - 4.0,
        m + 8.0
    );
    for (k, (name, colour, pts)) in series.iter().enumerate() {
        let step = (pts.len() / 2000).max(1);
        let mut d = String::new();
        for (i, &(x, y)) in pts.iter().step_by(step).enumerate() {
            let _ = write!(
                d,
                "{}{:.1},{:.1} ",
                if i == 0 { "M" } else { "L" },
                sx(x),
                sy(y)
            );
        }
        // A sparse series (one value per program line, say) also gets a marker at each point: a single
        // point draws no line.
        if pts.len() <= 100 {
            for &(x, y) in pts {
                let _ = write!(
                    s,
                    "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"5\" fill=\"{colour}\"/>",
                    sx(x),
                    sy(y)
                );
            }
        }
        // Legend: a swatch of the series' colour, the name in black.
        let lx = m + 8.0 + 110.0 * k as f64;
        let _ = write!(
            s,
            "<path d=\"{d}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"1.2\"/>\
             <line x1=\"{x:.1}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"{colour}\" stroke-width=\"3\"/>\
             <text x=\"{:.1}\" y=\"{}\" font-size=\"11\">{}</text>",
            lx + 12.0,
            lx + 16.0,
            m - 8.0,
            esc(name),
            x = lx,
            y = m - 12.0,
        );
    }
    s.push_str("</svg>");
    s
}

/// The toolpath in XY (mm) as dots coloured by the error (µm): blue 0 → red at `max_um`.
pub fn toolpath_chart(pts: &[(f64, f64, f64)], max_um: f64) -> String {
    let (w, h, m) = (760.0, 420.0, 40.0);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y, _) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let span = (x1 - x0).max(y1 - y0).max(1e-6);
    let k = ((w - 2.0 * m) / span).min((h - 2.0 * m) / span);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">\
         <rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\
         <text x=\"{m}\" y=\"20\" font-size=\"12\">x–y of the TCP (mm, world), colour: |e| from 0 (blue) to {max_um:.0} µm (red)</text>"
    );
    let step = (pts.len() / 4000).max(1);
    for &(x, y, e) in pts.iter().step_by(step) {
        let t = (e / max_um.max(1e-9)).clamp(0.0, 1.0);
        let (r, b) = ((255.0 * t) as u8, (255.0 * (1.0 - t)) as u8);
        let _ = write!(
            s,
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"1.6\" fill=\"rgb({r},40,{b})\"/>",
            m + (x - x0) * k,
            h - m - (y - y0) * k
        );
    }
    s.push_str("</svg>");
    s
}

/// The page: `summary` (summary.json as a value), per-program-line rows (line, N, s range mm, max |e| µm),
/// the figures.
pub fn report_html(summary: &Value, lines: &[LineRow], figures: &[Figure]) -> String {
    let mut h = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>Correction report</title>\
         <style>body{font-family:sans-serif;max-width:1000px;margin:auto}table{border-collapse:collapse}\
         td,th{border:1px solid #bbb;padding:2px 8px;text-align:right}th{background:#eee}\
         td.l{text-align:left}figure{margin:1em 0}figure svg{max-width:100%;height:auto}</style></head><body>\n",
    );
    let job = summary.get("job").and_then(Value::as_str).unwrap_or("");
    let _ = writeln!(
        h,
        "<h1>Correction report</h1><p>Job <code>{}</code> · feed {} mm/s · dt {} s · threshold {} µm · stations every {} mm</p>",
        esc(job),
        num(summary, "/feed_mm_s", 2),
        num(summary, "/dt_s", 6),
        num(summary, "/threshold_um", 0),
        num(summary, "/station_spacing_mm", 2)
    );
    h.push_str("<h2>Stages (Table 2)</h2><table id=\"stages\"><tr><th>stage</th><th>cord error (µm)</th><th>accumulated error (mm²)</th><th>RMS (µm)</th><th>below threshold (%)</th><th>cycle time (s)</th><th>status</th><th class=\"l\">what it did</th></tr>\n");
    for st in ["initial", "compensated", "optimised"] {
        let p = format!("/stages/{st}");
        if summary.pointer(&p).is_none() {
            continue;
        }
        let share = summary
            .pointer(&format!("{p}/share_below_threshold"))
            .and_then(Value::as_f64)
            .map_or("–".into(), |x| format!("{:.1}", 100.0 * x));
        let status = |k: &str| {
            summary
                .pointer(&format!("/statuses/{st}/{k}"))
                .and_then(Value::as_str)
                .unwrap_or("")
                .to_string()
        };
        let _ = writeln!(
            h,
            "<tr><td class=\"l\">{st}</td><td>{}</td><td>{}</td><td>{}</td><td>{share}</td><td>{}</td><td class=\"l\">{}</td><td class=\"l\">{}</td></tr>",
            num(summary, &format!("{p}/cord_error_um"), 1),
            num(summary, &format!("{p}/accumulated_error_mm2"), 5),
            num(summary, &format!("{p}/rms_error_um"), 1),
            num(summary, &format!("{p}/cycle_time_s"), 3),
            esc(&status("status")),
            esc(&status("reason"))
        );
    }
    h.push_str("</table>\n");
    if let Some(g) = summary.get("gains") {
        let _ = writeln!(
            h,
            "<p>Gains: {}</p>",
            esc(&serde_json::to_string(g).unwrap_or_default())
        );
    }
    h.push_str("<h2>Cutting sections</h2><table id=\"sections\"><tr><th>stage</th><th>program lines</th><th>s (mm)</th><th>cord error (µm)</th><th>accumulated (mm²)</th></tr>\n");
    for st in ["initial", "compensated", "optimised"] {
        let secs = summary
            .pointer(&format!("/stages/{st}/sections"))
            .and_then(Value::as_array);
        for sec in secs.into_iter().flatten() {
            let _ = writeln!(
                h,
                "<tr><td class=\"l\">{st}</td><td>{}–{}</td><td>{}–{}</td><td>{}</td><td>{}</td></tr>",
                num(sec, "/lines/0", 0),
                num(sec, "/lines/1", 0),
                num(sec, "/s_mm/0", 1),
                num(sec, "/s_mm/1", 1),
                num(sec, "/cord_error_um", 1),
                num(sec, "/accumulated_error_mm2", 5)
            );
        }
    }
    h.push_str("</table>\n<h2>Error per program line (final stage, in cut)</h2><table id=\"lines\"><tr><th>line</th><th>N</th><th>s (mm)</th><th>max |e| (µm)</th></tr>\n");
    for (l, n, a, b, e) in lines {
        let _ = writeln!(
            h,
            "<tr><td>{l}</td><td>{}</td><td>{a:.1}–{b:.1}</td><td>{e:.1}</td></tr>",
            n.map(|n| n.to_string()).unwrap_or_default()
        );
    }
    h.push_str("</table>\n<h2>Figures</h2>\n");
    for f in figures {
        let _ = writeln!(
            h,
            "<figure><figcaption>{}</figcaption>{}</figure>",
            esc(&f.title),
            inline_svg(&f.svg)
        );
    }
    h.push_str("</body></html>\n");
    h
}
