//! Pins the convergence of the tri-dexel engine with the dexel spacing (issue 4, test g): on the straight
//! half-immersion up-milling pass, the chip-thickness RMS error against f_z·sin φ and the mean-force error against
//! the closed form stay small from 0.4 mm down to 0.05 mm, and the coarse grid is not better than the fine one.
//! `cargo test -p cutter-proc --test dexel_convergence -- --ignored --nocapture` prints the full study
//! (errors, memory, µs per step in the test profile — informative only, speed is benchmarked in benches/).

mod common;

use std::f64::consts::PI;
use std::time::Instant;

use common::*;
use cutter_proc::{
    paper_case, AnalyticEngine, CutterEngine, DexelEngine, DexelParameters, StockBox,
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
    study_with(DexelParameters {
        spacing,
        ..Default::default()
    })
}

fn study_with(dp: DexelParameters) -> Row {
    let spacing = dp.spacing;
    let case = paper_case();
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
                let ha = ana.chip_thickness()[i];
                if ha > 0.0 {
                    se += (dex.chip_thickness()[i] - ha).powi(2);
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

#[test]
fn coarse_and_default_spacing_errors() {
    let coarse = study(0.4e-3);
    let default = study(DexelParameters::default().spacing);
    print(&coarse);
    print(&default);
    for r in [&coarse, &default] {
        assert!(r.rms < 0.05 && r.force_err < 0.02);
    }
    // the volume error of a coarse grid is the quantisation of the cut's side face (ae = 5 mm = 12.5 cells)
    assert!(coarse.vol_err.abs() < 0.05 && default.vol_err.abs() < 0.001);
    assert!(default.rms <= coarse.rms * 1.05);
}

#[test]
#[ignore = "study: prints errors, memory and time against the spacing"]
fn spacing_study() {
    for s in [0.8e-3, 0.4e-3, 0.2e-3, 0.1e-3, 0.05e-3] {
        print(&study(s));
    }
    for deg in [10.0, 5.0, 2.5, 1.25] {
        println!("max sub-step angle {deg}°:");
        print(&study_with(DexelParameters {
            max_substep_angle: f64::to_radians(deg),
            ..Default::default()
        }));
    }
}
