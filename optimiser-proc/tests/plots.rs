//! Pins that the three result figures (error along s, distribution, feed profile) are written as SVG and PNG with
//! readable content (legend text in the SVG, non-trivial PNG) and that bad input is an error, not a panic; the
//! spindle torque and power figures alike, on the closed-form torque of a two-flute cutter at half immersion.

use std::path::PathBuf;

use optimiser_proc::metrics::Histogram;
use optimiser_proc::plots::{
    min_max, plot_distribution, plot_error_along_s, plot_speed_profile, plot_spindle_load,
    plot_spindle_power, plot_spindle_torque, PlotError, PlotFiles,
};

fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "optimiser-proc-plots-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn check(files: &PlotFiles, labels: &[&str]) {
    let png = std::fs::metadata(&files.png).expect("png written").len();
    assert!(png > 5_000, "{} is only {png} bytes", files.png.display());
    let head = std::fs::read(&files.png).unwrap();
    assert_eq!(&head[..8], b"\x89PNG\r\n\x1a\n");
    let svg = std::fs::read_to_string(&files.svg).expect("svg written");
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    for l in labels {
        assert!(
            svg.contains(l),
            "{} lacks legend text {l}",
            files.svg.display()
        );
    }
}

/// ‖e‖(s) of an entry/exit transient: steady error plus decaying peaks at s = 2 mm and 12 mm (m, m).
fn error_signal(steady: f64, peak: f64) -> Vec<(f64, f64)> {
    (0..=1400)
        .map(|k| {
            let s = k as f64 * 1e-5;
            let bump = |s0: f64| {
                if s >= s0 {
                    peak * (-(s - s0) / 4e-4).exp()
                } else {
                    0.0
                }
            };
            (s, steady + bump(2e-3) + bump(12e-3))
        })
        .collect()
}

#[test]
fn error_along_s_figure() {
    let dir = out_dir("error");
    let initial = error_signal(280e-6, 40e-6);
    let compensated = error_signal(15e-6, 110e-6);
    let series: [(&str, &[(f64, f64)]); 2] = [("initial", &initial), ("compensated", &compensated)];
    let files = plot_error_along_s(&dir.join("fig3_error_along_s"), &series, 50e-6).unwrap();
    assert_eq!(files.svg, dir.join("fig3_error_along_s.svg"));
    assert_eq!(files.png, dir.join("fig3_error_along_s.png"));
    check(&files, &["initial", "compensated", "threshold 50"]);
}

#[test]
fn distribution_figure() {
    let dir = out_dir("dist");
    let um = 1e-6;
    let initial: Vec<f64> = (0..300).map(|k| (150.0 + k as f64) * um).collect();
    let compensated: Vec<f64> = (0..300).map(|k| (k as f64 * 0.4) * um).collect();
    let hi = Histogram::from_values(&initial, 50.0 * um).unwrap();
    let hc = Histogram::from_values(&compensated, 50.0 * um).unwrap();
    let files =
        plot_distribution(&dir.join("fig5"), &[("initial", &hi), ("compensated", &hc)]).unwrap();
    check(&files, &["initial", "compensated", "50 µm groups"]);

    // Mismatched bin widths are refused.
    let h20 = Histogram::from_values(&initial, 20.0 * um).unwrap();
    let err = plot_distribution(&dir.join("bad"), &[("a", &hi), ("b", &h20)]).unwrap_err();
    assert!(matches!(err, PlotError::InvalidInput { .. }), "{err}");
    assert!(plot_distribution(&dir.join("none"), &[]).is_err());
}

#[test]
fn speed_profile_figure() {
    let dir = out_dir("speed");
    let nominal: Vec<(f64, f64)> = (0..=140).map(|k| (k as f64 * 1e-4, 37.5e-3)).collect();
    let optimised: Vec<(f64, f64)> = nominal
        .iter()
        .map(|&(s, f)| {
            (
                s,
                if (1.8e-3..3.5e-3).contains(&s) {
                    0.6 * f
                } else {
                    f
                },
            )
        })
        .collect();
    let series: [(&str, &[(f64, f64)]); 2] = [("original", &nominal), ("optimised", &optimised)];
    let files = plot_speed_profile(&dir.join("nested/fig4a"), &series).unwrap();
    check(&files, &["original", "optimised", "feed (mm/s)"]);
}

#[test]
fn bad_series_are_errors() {
    let dir = out_dir("bad");
    let empty: [(&str, &[(f64, f64)]); 1] = [("x", &[])];
    assert!(matches!(
        plot_error_along_s(&dir.join("a"), &empty, 50e-6),
        Err(PlotError::InvalidInput { .. })
    ));
    let nan = [(0.0, f64::NAN)];
    let s: [(&str, &[(f64, f64)]); 1] = [("x", &nan)];
    assert!(matches!(
        plot_speed_profile(&dir.join("b"), &s),
        Err(PlotError::InvalidInput { .. })
    ));
    let one = [(1e-3, 2e-5)];
    let s: [(&str, &[(f64, f64)]); 1] = [("single", &one)];
    assert!(plot_error_along_s(&dir.join("c"), &s, -1.0).is_err());
    // A single point is drawable (degenerate ranges are widened).
    check(
        &plot_error_along_s(&dir.join("c"), &s, 50e-6).unwrap(),
        &["single"],
    );
    // An unwritable location is an error, not a panic.
    let blocker = dir.join("file");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(&blocker, b"x").unwrap();
    assert!(plot_error_along_s(&blocker.join("sub/fig"), &s, 50e-6).is_err());
}

/// Spindle torque (N·m) of a two-flute D10 cutter in a half-immersion shoulder at 11 250 rpm, tooth by tooth:
/// T(φ) = R·Σ_j a·(K_tc·f_z·sin φ_j + K_te) over the teeth φ_j ∈ [90°, 180°] (Altintas, §2.2), 0 before the
/// entry at t = 0.02 s; with the power τ·Ω.
fn spindle_signal() -> [Vec<(f64, f64)>; 2] {
    let omega = 11250.0 * std::f64::consts::TAU / 60.0;
    let (r, a, fz, ktc, kte) = (5e-3, 2e-3, 1e-4, 733.5e6, 13e3);
    let torque: Vec<(f64, f64)> = (0..1000)
        .map(|k| {
            let t = k as f64 * 1e-4;
            let tq = if t < 0.02 {
                0.0
            } else {
                (0..2)
                    .map(|j| {
                        let phi = (omega * t + j as f64 * std::f64::consts::PI)
                            .rem_euclid(std::f64::consts::TAU);
                        if (std::f64::consts::FRAC_PI_2..=std::f64::consts::PI).contains(&phi) {
                            r * a * (ktc * fz * phi.sin() + kte)
                        } else {
                            0.0
                        }
                    })
                    .sum()
            };
            (t, tq)
        })
        .collect();
    let power = torque.iter().map(|&(t, q)| (t, q * omega)).collect();
    [torque, power]
}

#[test]
fn spindle_torque_and_power_figures() {
    let dir = out_dir("spindle");
    let [torque, power] = spindle_signal();
    // The signal itself: peak torque R·a·(K_tc·f_z + K_te) = 0.8635 N·m, power up to 1017 W.
    let peak = torque.iter().map(|p| p.1).fold(0.0, f64::max);
    assert!(
        (peak - 5e-3 * 2e-3 * (733.5e6 * 1e-4 + 13e3)).abs() < 1e-3,
        "{peak}"
    );
    let t: [(&str, &[(f64, f64)]); 1] = [("compensated", &torque)];
    let files = plot_spindle_torque(&dir.join("spindle_torque"), &t).unwrap();
    check(
        &files,
        &["compensated", "Spindle torque over time", "torque (N·m)"],
    );
    let p: [(&str, &[(f64, f64)]); 1] = [("compensated", &power)];
    let files = plot_spindle_power(&dir.join("spindle_power"), &p).unwrap();
    check(
        &files,
        &["compensated", "Spindle power over time", "power (W)"],
    );
    // The power axis reaches the peak power (ticks up to at least 800 W).
    let svg = std::fs::read_to_string(&files.svg).unwrap();
    assert!(
        svg.contains(">\n800\n<") || svg.contains(">800<"),
        "800 W tick"
    );
    // Non-finite or empty data is refused.
    let nan = [(0.0, f64::NAN)];
    let s: [(&str, &[(f64, f64)]); 1] = [("x", &nan)];
    assert!(matches!(
        plot_spindle_torque(&dir.join("n"), &s),
        Err(PlotError::InvalidInput { .. })
    ));
    let empty: [(&str, &[(f64, f64)]); 1] = [("x", &[])];
    assert!(plot_spindle_power(&dir.join("e"), &empty).is_err());
}

#[test]
fn spindle_load_of_the_stages_run_csvs_keeps_the_tooth_peaks() {
    use nalgebra::Vector3;
    use optimiser_proc::record::{run_csv, StepRecord};
    let dir = out_dir("spindle-runs");
    std::fs::create_dir_all(&dir).unwrap();
    let [torque, power] = spindle_signal();
    let recs: Vec<StepRecord> = torque
        .iter()
        .zip(&power)
        .map(|(&(t, q), &(_, p))| StepRecord {
            t,
            s: t * 0.0375,
            feed: 0.0375,
            nominal: Vector3::zeros(),
            commanded: Vector3::zeros(),
            actual: Vector3::zeros(),
            force: Vector3::zeros(),
            in_cut: q > 0.0,
            max_chip: 0.0,
            removed_volume: 0.0,
            spindle_torque: q,
            spindle_power: p,
        })
        .collect();
    let csv = dir.join("run_compensated.csv");
    std::fs::write(&csv, run_csv(&recs)).unwrap();
    let files = plot_spindle_load(&dir, &[("compensated", csv.as_path())], 400_000, 100).unwrap();
    assert_eq!(files[0].svg, dir.join("spindle_torque.svg"));
    assert_eq!(files[1].png, dir.join("spindle_power.png"));
    check(&files[0], &["compensated", "torque (N·m)"]);
    check(&files[1], &["compensated", "power (W)"]);
    // The min-max reduction keeps the extremes of the tooth passages (1000 points → 100 in 50 groups of 20,
    // peak ≈ 1017 W) and the time order.
    let reduced = min_max(&power, 100);
    assert!(reduced.len() <= 100);
    let peak = power.iter().map(|p| p.1).fold(0.0, f64::max);
    assert_eq!(reduced.iter().map(|p| p.1).fold(0.0, f64::max), peak);
    assert!(reduced.windows(2).all(|w| w[0].0 <= w[1].0));
    // Every group keeps its own extremes: the largest power of each tooth passage is there.
    for g in power.chunks(20) {
        let hi = g.iter().map(|p| p.1).fold(0.0, f64::max);
        assert!(reduced.contains(&g.iter().copied().find(|p| p.1 == hi).unwrap()));
    }
    // A missing or malformed run CSV is an error at its file.
    let missing = dir.join("none.csv");
    assert!(matches!(
        plot_spindle_load(&dir, &[("x", missing.as_path())], 10, 10),
        Err(PlotError::InvalidInput { .. })
    ));
}
