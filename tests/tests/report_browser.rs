//! `report.html` in a real browser (issue 14): headless Chromium lays out the report of a real run (the launcher
//! on the short G-code job) and every figure — each figure file the run wrote (`report::PLOTTED`) and the ones
//! the report draws itself — must be there AND drawn — its `<svg>` box a real size on the page,
//! graphical elements with a non-empty box inside it, and coloured pixels (the data: series, bars, dots; axes,
//! grid and text are grey or black) inside that box in a screenshot of the page. A second test shows that the
//! check fails on a report with a figure missing, a figure with axes but no data, and a figure of zero size.
//!
//! How: the report is copied with a small probe script appended (the report itself has none) and loaded with
//! `chromium --headless --dump-dom`; the script measures each `<figure>` (`getBoundingClientRect`) and writes
//! the figures as JSON into the dumped DOM. The shipped report (without the probe) is then screenshot at the
//! page's full height and the pixels inside each figure's box are counted.
//! Without Chromium on PATH (or `$CHROMIUM`) the tests print a notice and pass, unless `REQUIRE_BROWSER=1`
//! (CI: `.ci/run` installs Chromium and sets it), where they fail.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use cosim_tests::*;
use optimiser_proc::outputs::report::{line_chart, report_html, toolpath_chart, Figure, PLOTTED};
use serde_json::Value;

/// Captions (prefixes) of the figures the report draws itself, beside the plotters figures of the results
/// folder it inlines ([`PLOTTED`]: each whose `<stem>.svg` the run wrote).
const DRAWN: [&str; 3] = [
    "Milling force over time",
    "Toolpath in XY",
    "Largest error per program line",
];

/// The probe: measures every figure after layout and writes the result into the DOM as JSON.
const PROBE: &str = r#"<script>
(function () {
  var out = { width: document.documentElement.scrollWidth, height: document.documentElement.scrollHeight, figures: [] };
  var figs = document.querySelectorAll('figure');
  for (var i = 0; i < figs.length; i++) {
    var f = figs[i], cap = f.querySelector('figcaption'), svg = f.querySelector('svg');
    var r = svg ? svg.getBoundingClientRect() : { left: 0, top: 0, width: 0, height: 0 };
    var marks = 0;
    if (svg) {
      var els = svg.querySelectorAll('path,polyline,polygon,line,circle,ellipse,rect');
      for (var k = 0; k < els.length; k++) {
        var b = els[k].getBoundingClientRect();
        if (b.width > 0 || b.height > 0) marks++;
      }
    }
    out.figures.push({ caption: cap ? cap.textContent : '', svg: !!svg, marks: marks,
      x: r.left + window.scrollX, y: r.top + window.scrollY, w: r.width, h: r.height });
  }
  var pre = document.createElement('pre');
  pre.id = 'probe-result';
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
})();
</script>"#;

/// The browser: `$CHROMIUM` (when set, nothing else; missing if it is not a file), else `chromium` or
/// `chromium-browser` on PATH.
fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CHROMIUM") {
        return Some(PathBuf::from(p)).filter(|p| p.is_file());
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|d| [d.join("chromium"), d.join("chromium-browser")])
        .find(|p| p.is_file())
}

/// The browser, or `None` after a notice when it may be missing (fails under `REQUIRE_BROWSER=1`).
fn browser_or_skip() -> Option<PathBuf> {
    let found = chromium();
    if found.is_none() {
        assert!(
            std::env::var("REQUIRE_BROWSER").as_deref() != Ok("1"),
            "REQUIRE_BROWSER=1 but no chromium on PATH (nor $CHROMIUM): \
             DEBIAN_FRONTEND=noninteractive apt-get install -y chromium"
        );
        eprintln!("NOTICE: report_browser skipped: no chromium on PATH (set REQUIRE_BROWSER=1 to fail instead)");
    }
    found
}

/// Run headless Chromium on `page` with `args` (its own profile in `dir`), under a watchdog; its stdout.
/// (Output goes to files: a DOM dump of the report is larger than a pipe's buffer, which nobody reads before
/// the browser exits.)
fn run_chromium(browser: &Path, dir: &Path, args: &[String], page: &Path) -> String {
    use std::os::unix::process::CommandExt;
    let (out, err) = (dir.join("chromium.out"), dir.join("chromium.err"));
    let mut cmd = Command::new(browser);
    cmd.stdin(std::process::Stdio::null())
        .stdout(std::fs::File::create(&out).unwrap())
        .stderr(std::fs::File::create(&err).unwrap())
        .process_group(0);
    cmd.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--hide-scrollbars",
        "--no-first-run",
        "--disable-extensions",
        "--disable-dev-shm-usage",
        "--force-device-scale-factor=1",
    ])
    .arg(format!("--user-data-dir={}", dir.join("profile").display()))
    .args(args)
    .arg(format!("file://{}", page.display()));
    let (o, _) = wait_limit(cmd.spawn().unwrap(), Duration::from_secs(120))
        .unwrap_or_else(|e| panic!("chromium {args:?}: {e}"));
    let text =
        |p: &Path| String::from_utf8_lossy(&std::fs::read(p).unwrap_or_default()).into_owned();
    assert!(o.status.success(), "chromium {args:?}: {}", text(&err));
    text(&out)
}

/// One figure as the browser laid it out.
#[derive(Debug)]
struct Rendered {
    caption: String,
    /// Box of its `<svg>` on the page (CSS px): x, y, width, height.
    rect: [f64; 4],
    /// Graphical elements of the SVG with a non-empty box.
    marks: u64,
    /// Coloured pixels (the data) inside the box in the screenshot.
    coloured: usize,
}

impl Rendered {
    /// Why the figure is not rendered, if it is not.
    fn defect(&self) -> Option<String> {
        let [_, _, w, h] = self.rect;
        if w < 100.0 || h < 60.0 {
            return Some(format!("box {w}×{h} px"));
        }
        if self.marks < 3 {
            return Some(format!("{} drawn elements", self.marks));
        }
        // The data: more than the legend swatches of an empty chart (≈ 40 px each), as much as one marker
        // of a single value (≈ 80 px) with its swatch.
        let least = 75;
        if self.coloured < least {
            return Some(format!(
                "{} coloured pixels (< {least}: no data drawn)",
                self.coloured
            ));
        }
        None
    }
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&nbsp;", "\u{a0}")
        .replace("&amp;", "&")
}

/// Render the report file `report` headless: every figure's layout and its coloured pixels.
fn render(browser: &Path, report: &Path) -> Vec<Rendered> {
    let dir = report.parent().unwrap();
    let html = std::fs::read_to_string(report).unwrap();
    let probe = dir.join("probe.html");
    let at = html.rfind("</body>").expect("</body> in the report");
    std::fs::write(&probe, format!("{}{PROBE}{}", &html[..at], &html[at..])).unwrap();
    let dom = run_chromium(
        browser,
        dir,
        &["--window-size=1200,900".into(), "--dump-dom".into()],
        &probe,
    );
    let start = dom
        .find("<pre id=\"probe-result\">")
        .unwrap_or_else(|| panic!("probe result in the DOM dump: {dom:.400}"))
        + "<pre id=\"probe-result\">".len();
    let end = start + dom[start..].find("</pre>").unwrap();
    let v: Value = serde_json::from_str(&unescape(&dom[start..end])).unwrap();
    let (pw, ph) = (
        v["width"].as_f64().unwrap().ceil() as u32,
        v["height"].as_f64().unwrap().ceil() as u32,
    );
    // The shipped page itself, at its full height.
    let shot = dir.join("report.png");
    let _ = run_chromium(
        browser,
        dir,
        &[
            format!("--window-size={},{}", pw.max(1200), ph.max(900)),
            format!("--screenshot={}", shot.display()),
        ],
        report,
    );
    let png = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = png.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    assert!(
        channels >= 3,
        "screenshot colour type {:?}",
        info.color_type
    );
    let (iw, ih) = (info.width as usize, info.height as usize);
    let pixel = |x: usize, y: usize| {
        let o = (y * iw + x) * channels;
        [buf[o], buf[o + 1], buf[o + 2]]
    };
    // Not blank: the page shows something other than its white background.
    let inked = (0..ih)
        .step_by(4)
        .flat_map(|y| (0..iw).step_by(4).map(move |x| (x, y)))
        .filter(|&(x, y)| pixel(x, y) != [255, 255, 255])
        .count();
    assert!(
        inked > 1000,
        "screenshot nearly blank: {inked} inked samples"
    );
    v["figures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            let rect = ["x", "y", "w", "h"].map(|k| f[k].as_f64().unwrap_or(0.0));
            let (x0, y0) = (rect[0].max(0.0) as usize, rect[1].max(0.0) as usize);
            let (x1, y1) = (
                ((rect[0] + rect[2]) as usize).min(iw),
                ((rect[1] + rect[3]) as usize).min(ih),
            );
            let coloured = (y0..y1)
                .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                .filter(|&(x, y)| {
                    let p = pixel(x, y);
                    let (lo, hi) = (p.iter().min().unwrap(), p.iter().max().unwrap());
                    hi - lo > 60
                })
                .count();
            Rendered {
                caption: f["caption"].as_str().unwrap_or("").to_string(),
                rect,
                marks: f["marks"].as_u64().unwrap_or(0),
                coloured,
            }
        })
        .collect()
}

/// The figures of `expected` that are missing or not rendered, with the reason.
fn defects(figs: &[Rendered], expected: &[&str]) -> Vec<String> {
    let mut out: Vec<String> = figs
        .iter()
        .filter_map(|f| f.defect().map(|d| format!("{:?}: {d}", f.caption)))
        .collect();
    for e in expected {
        if !figs.iter().any(|f| f.caption.starts_with(e)) {
            out.push(format!("{e:?}: missing"));
        }
    }
    out
}

#[test]
fn every_figure_of_a_real_runs_report_renders_in_chromium() {
    let Some(browser) = browser_or_skip() else {
        return;
    };
    let out = scratch("report-browser");
    let o = launch(
        &job("tests/jobs/short-gcode.toml"),
        &out,
        &["--", "--until", "compensated"],
        Duration::from_secs(600),
    )
    .unwrap();
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    let figs = render(&browser, &out.join("report.html"));
    for f in &figs {
        println!(
            "{:<60} box {:>6.0}×{:<5.0} at y {:>6.0}  {:>5} elements  {:>7} coloured px",
            f.caption, f.rect[2], f.rect[3], f.rect[1], f.marks, f.coloured
        );
    }
    // Every figure file of the results folder is in the report, and the report's own figures.
    let mut expected: Vec<&str> = PLOTTED
        .iter()
        .filter(|(stem, _)| out.join(format!("{stem}.svg")).is_file())
        .map(|p| p.1)
        .collect();
    for stem in ["error_along_s", "error_distribution", "speed_profile"] {
        assert!(out.join(format!("{stem}.svg")).is_file(), "{stem}.svg");
    }
    expected.extend(DRAWN);
    let bad = defects(&figs, &expected);
    assert!(bad.is_empty(), "figures not rendered: {bad:#?}");
    assert_eq!(figs.len(), expected.len(), "one figure each: {figs:#?}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_check_fails_on_a_missing_an_empty_and_a_zero_size_figure() {
    let Some(browser) = browser_or_skip() else {
        return;
    };
    let dir = scratch("report-browser-bad");
    let pts: Vec<(f64, f64)> = (0..200)
        .map(|i| (i as f64 * 0.01, (i as f64 * 0.1).sin()))
        .collect();
    let xy: Vec<(f64, f64, f64)> = (0..200)
        .map(|i| (i as f64, (i as f64 * 0.05).cos() * 20.0, i as f64 * 0.3))
        .collect();
    let figures = vec![
        Figure {
            title: "good line chart".into(),
            svg: line_chart("t (s)", "f (N)", &[("fy_n", "#1f77b4", pts)]),
        },
        Figure {
            title: "good toolpath".into(),
            svg: toolpath_chart(&xy, 60.0),
        },
        Figure {
            title: "axes without data".into(),
            svg: line_chart("t (s)", "f (N)", &[("fy_n", "#1f77b4", vec![])]),
        },
        Figure {
            title: "zero size".into(),
            svg: "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"0\" height=\"0\"><rect width=\"10\" height=\"10\" fill=\"red\"/></svg>".into(),
        },
    ];
    let summary = serde_json::json!({"job": "bad.toml"});
    let report = dir.join("report.html");
    std::fs::write(&report, report_html(&summary, &[], &figures)).unwrap();
    let figs = render(&browser, &report);
    println!("{figs:#?}");
    let bad = defects(
        &figs,
        &[
            "good line chart",
            "good toolpath",
            "axes without data",
            "zero size",
            "a figure not in the page",
        ],
    );
    println!("{bad:#?}");
    assert_eq!(bad.len(), 3, "three defects: {bad:#?}");
    assert!(bad[0].starts_with("\"axes without data\""), "{bad:?}");
    assert!(bad[1].starts_with("\"zero size\": box 0"), "{bad:?}");
    assert_eq!(bad[2], "\"a figure not in the page\": missing");
    let _ = std::fs::remove_dir_all(&dir);
}
