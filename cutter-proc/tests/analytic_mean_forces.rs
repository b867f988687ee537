//! Pins the analytic engine's mean force and moment over one spindle revolution against the closed form of
//! Altintas (ch. 2, with edge terms; derived in `common::closed_form_mean`) within 0.5 %, for half-immersion
//! up-milling and down-milling of the paper's case (variable pitch 170/190°, helix 30°, 16 slices).

mod common;

use std::f64::consts::PI;

use common::*;
use cutter_proc::{paper_case, AnalyticEngine, CutterEngine, StockBox};
use nalgebra::Vector3;

const AP: f64 = 2e-3;
const FZ: f64 = 1e-4;

fn run(up_milling: bool) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let case = paper_case();
    let tip_z = -AP;
    let yc = 0.02;
    let (ylo, yhi) = if up_milling {
        (yc, yc + 0.05)
    } else {
        (yc - 0.05, yc)
    };
    let stock = StockBox::new([-1.0, ylo, tip_z], [1.0, yhi, 0.0]).unwrap();
    let mut eng =
        AnalyticEngine::new(case.tool.clone(), case.coefficients, case.parameters, stock).unwrap();
    let omega = case.parameters.spindle_speed;
    let period = 2.0 * PI / omega;
    let f_rev = FZ * 2.0;
    let v = Vector3::new(f_rev / period, 0.0, 0.0);
    let m = 3600;
    eng.reset(period / m as f64);
    let avg = revolution_average(
        &mut eng,
        0.37 * period,
        period,
        m,
        Vector3::new(0.0, yc, tip_z),
        down(),
        v,
    );
    let (phi_st, phi_ex) = if up_milling {
        (0.0, PI / 2.0)
    } else {
        (PI / 2.0, PI)
    };
    let (f_cf, m_cf) = closed_form_mean(
        &case.coefficients,
        phi_st,
        phi_ex,
        AP,
        f_rev,
        2,
        case.tool.radius(),
        case.tool.helix_angle,
    );
    (avg.force, f_cf, avg.moment, m_cf)
}

fn check(label: &str, sim: Vector3<f64>, cf: Vector3<f64>, tol: f64) {
    println!("{label}: engine {sim:?}  closed form {cf:?}");
    for i in 0..3 {
        let err = (sim[i] - cf[i]).abs();
        // each component within tol of itself; components below 5 % of the norm within tol of the norm
        let scale = cf[i].abs().max(0.05 * cf.norm());
        assert!(
            err <= tol * scale,
            "{label}[{i}]: engine {} vs closed form {} (rel {:.3e})",
            sim[i],
            cf[i],
            err / scale
        );
    }
}

#[test]
fn up_milling_half_immersion_mean_matches_closed_form() {
    let (f, fcf, m, mcf) = run(true);
    check("up force", f, fcf, 5e-3);
    check("up moment", m, mcf, 5e-3);
    // sanity of the oracle itself: up-milling pushes the tool against the feed (−x) and toward the material side (+y)?
    assert!(fcf.x < 0.0);
}

#[test]
fn down_milling_half_immersion_mean_matches_closed_form() {
    let (f, fcf, m, mcf) = run(false);
    check("down force", f, fcf, 5e-3);
    check("down moment", m, mcf, 5e-3);
}
