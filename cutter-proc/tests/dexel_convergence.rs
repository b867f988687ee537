//! Pins the convergence of the tri-dexel engine with the dexel spacing (issue 4, test g): on the straight
//! half-immersion up-milling pass, the chip-thickness RMS error against f_z·sin φ (over every element that cuts in
//! either model) and the mean-force error against the closed form decrease from 0.8 mm (coarser than a chip) to
//! 0.2 mm and meet the (a)/(b) tolerances at 0.4 and 0.2 mm, with the sliced band = ap and 0.5 / 1 mm above the
//! stock's top face.
//! `cargo test -p cutter-proc --test dexel_convergence -- --ignored --nocapture` prints the full study
//! (errors, memory, µs per step in the test profile — informative only, speed is benchmarked in benches/).

mod common;

use std::f64::consts::PI;
use std::time::Instant;

use common::*;
use cutter_proc::{
    paper_case, AnalyticEngine, CutterCase, CutterEngine, CuttingParameters, DexelEngine,
    DexelParameters, StockBox,
};
use nalgebra::Vector3;

const AP: f64 = 2e-3;
const FZ: f64 = 1e-4;

struct Row {
    spacing: f64,
    rms: f64,
    force_err: f64,
    vol_err: f64,
    rays: usize,
    mem: usize,
    us_per_step: f64,
}

fn study(spacing: f64) -> Row {
    study_with(
        DexelParameters {
            spacing,
            ..Default::default()
        },
        paper_case().parameters,
    )
}

/// The pass at `spacing` with the sliced band `sliced` (m) in `slices` slices.
fn study_sliced(spacing: f64, sliced: f64, slices: usize) -> Row {
    study_with(
        DexelParameters {
            spacing,
            ..Default::default()
        },
        CuttingParameters {
            sliced_height: sliced,
            axial_slices: slices,
            ..paper_case().parameters
        },
    )
}

fn study_with(dp: DexelParameters, parameters: CuttingParameters) -> Row {
    let spacing = dp.spacing;
    let case = CutterCase {
        parameters,
        ..paper_case()
    };
    let lx = 0.016;
    let stock = StockBox::new([0.0, 0.0, -0.004], [lx, 0.008, 0.0]).unwrap();
    let mut dex = DexelEngine::new(
        case.tool.clone(),
        case.coefficients,
        case.parameters,
        stock,
        dp,
    )
    .unwrap();
    let mut ana =
        AnalyticEngine::new(case.tool.clone(), case.coefficients, case.parameters, stock).unwrap();
    let dt = 1e-4;
    dex.reset(dt);
    ana.reset(dt);
    let period = 2.0 * PI / case.parameters.spindle_speed;
    let vf = 2.0 * FZ / period;
    let x0 = -0.0052;
    let n_steps = ((lx + 0.0055 - x0) / (vf * dt)) as usize;
    let t_win = (0.008 - x0) / vf;
    let ns = dex.model().n_slices();
    let (mut se, mut ne, mut mean, mut nw, mut removed) =
        (0.0, 0usize, Vector3::zeros(), 0usize, 0.0);
    let start = Instant::now();
    for n in 0..n_steps {
        let t = n as f64 * dt;
        let st = state(
            t,
            Vector3::new(x0 + vf * t, 0.0, -AP),
            down(),
            Vector3::new(vf, 0.0, 0.0),
        );
        let r = dex.step(&st).unwrap();
        removed += r.removed_volume;
        if t >= t_win && t < t_win + 3.0 * period - 1e-9 {
            ana.step(&st).unwrap();
            mean += r.force;
            nw += 1;
            for i in 0..2 * ns {
                let (ha, hd) = (ana.chip_thickness()[i], dex.chip_thickness()[i]);
                // a dexel contact where the analytic engine has none (no material) is an error too
                if ha > 0.0 || hd > 0.0 {
                    se += (hd - ha).powi(2);
                    ne += 1;
                }
            }
        }
    }
    let elapsed = start.elapsed().as_secs_f64();
    mean /= nw as f64;
    let (cf, _) = closed_form_mean(
        &case.coefficients,
        0.0,
        PI / 2.0,
        AP,
        2.0 * FZ,
        2,
        case.tool.radius(),
        case.tool.helix_angle,
    );
    Row {
        spacing,
        rms: (se / ne as f64).sqrt() / FZ,
        force_err: (mean - cf).norm() / cf.norm(),
        vol_err: removed / (0.005 * AP * lx) - 1.0,
        rays: dex.workpiece().n_rays(),
        mem: dex.workpiece().memory_bytes(),
        us_per_step: elapsed / n_steps as f64 * 1e6,
    }
}

fn print(r: &Row) {
    println!(
        "spacing {:.3} mm: chip RMS {:.3} % f_z, |F̄ − F̄_cf|/|F̄_cf| {:.3} %, volume error {:+.4} %, {} rays, {:.2} MB, {:.1} µs/step",
        r.spacing * 1e3,
        100.0 * r.rms,
        100.0 * r.force_err,
        100.0 * r.vol_err,
        r.rays,
        r.mem as f64 / 1e6,
        r.us_per_step
    );
}

/// Checks the errors at 0.8, 0.4 and 0.2 mm: they decrease from the coarse grid to the default one (the 0.8 mm
/// grid is coarser than a chip: f_z = 0.1 mm), and the default grid meets the (a)/(b) tolerances.
fn check_convergence(rows: &[Row], label: &str) {
    for r in rows {
        print!("{label}: ");
        print(r);
    }
    let [coarse, mid, fine] = rows else {
        panic!("three spacings expected")
    };
    for r in [mid, fine] {
        assert!(r.rms < 0.05 && r.force_err < 0.02, "{label}: {}", r.spacing);
    }
    assert!(fine.rms < 0.25 * coarse.rms, "{label}: chip RMS");
    assert!(
        mid.rms < coarse.rms && fine.rms <= 1.05 * mid.rms,
        "{label}: chip RMS"
    );
    assert!(fine.force_err < coarse.force_err, "{label}: force");
    // the volume error of a coarse grid is the quantisation of the cut's side face (ae = 5 mm = 6.25 / 12.5
    // cells)
    assert!(
        mid.vol_err.abs() < 0.05 && fine.vol_err.abs() < 0.001,
        "{label}: volume"
    );
}

#[test]
fn errors_decrease_with_the_spacing() {
    let rows = [0.8e-3, 0.4e-3, DexelParameters::default().spacing].map(study);
    check_convergence(&rows, "band = ap");
}

#[test]
fn errors_decrease_with_the_spacing_with_a_band_above_the_top_face() {
    // sliced band 0.5 and 1 mm above the stock's top face (slices of 0.125 mm: ap = 16 slices exactly); the
    // slices above the face lie within one spacing of the top row of the coarse grids too
    for (h, n) in [(2.5e-3, 20), (3.0e-3, 24)] {
        let rows =
            [0.8e-3, 0.4e-3, DexelParameters::default().spacing].map(|s| study_sliced(s, h, n));
        check_convergence(&rows, &format!("band {} mm", h * 1e3));
    }
}

#[test]
#[ignore = "study: prints errors, memory and time against the spacing"]
fn spacing_study() {
    for s in [0.8e-3, 0.4e-3, 0.2e-3, 0.1e-3, 0.05e-3] {
        print(&study(s));
    }
    for deg in [10.0, 5.0, 2.5, 1.25] {
        println!("max sub-step angle {deg}°:");
        print(&study_with(
            DexelParameters {
                max_substep_angle: f64::to_radians(deg),
                ..Default::default()
            },
            paper_case().parameters,
        ));
    }
}
