//! The spindle torque and power of the run records (`optimiser_proc::record::spindle_load`) against the
//! closed-form mean cutting power of a shoulder cut with the linear mechanistic model (paper Eqs. 2–4): over
//! whole revolutions the tangential forces give
//!
//!   P̄ = K_tc·a_p·a_e·v_f + K_te·(a_p / cos β)·R·Ω·N·Δφ / 2π,
//!
//! the shear term being K_tc times the material removal rate (Σ f_z sin φ over the engaged arc sweeps
//! a_e = R(cos φ_st − cos φ_ex) per tooth) and the edge term the engaged edge length (helical, `edge_force_length
//! = edge`) times the cutting speed R·Ω for the N·Δφ/2π edges in cut on average. The radial and axial forces have
//! no moment about the tool axis, so τ = P/Ω = R·ΣF_t. Rigid robot (the nominal engagement), analytic cutter.

use cosim_tests::*;

#[test]
fn mean_spindle_power_of_a_steady_shoulder_cut_is_the_closed_form() {
    let out = scratch("spindle-load");
    let text = std::fs::read_to_string(job("tests/jobs/short.toml")).unwrap();
    // A 14 mm block: the half-immersion shoulder is steady for tool centres x ∈ [1453.44, 1462.44] mm.
    let (a, b) = (
        "min_mm = [1457.44, -50.0, 284.07]",
        "max_mm = [1463.44, 0.0, 306.07]",
    );
    assert!(text.contains(a) && text.contains(b));
    let text = text
        .replace(a, "min_mm = [1453.44, -50.0, 284.07]")
        .replace(b, "max_mm = [1467.44, 0.0, 306.07]");
    let jp = out.join("shoulder.toml");
    std::fs::write(&jp, text).unwrap();
    let mut set = InprocSet::start(&jp, "rigid", "analytic").unwrap();
    let params = optimiser_proc::workflow::WorkflowParams::from_job(&set.job);
    let traj = set.trajectory.clone();
    let sim = {
        let mut wf = set.workflow(&out, params);
        wf.initial(&traj).unwrap()
    };
    set.finish().unwrap();
    let recs = sim.records().unwrap();
    // Tool centre x ∈ [1455, 1461] mm: 6 mm at 37.5 mm/s = 0.16 s = 30 revolutions; keep whole revolutions.
    let omega = 11250.0 * std::f64::consts::TAU / 60.0;
    let rev = std::f64::consts::TAU / omega;
    let steady: Vec<_> = recs
        .iter()
        .filter(|r| r.nominal.x >= 1.455 && r.nominal.x <= 1.461)
        .collect();
    let t0 = steady[0].t;
    let revs = ((steady[steady.len() - 1].t - t0) / rev).floor();
    let window: Vec<_> = steady
        .iter()
        .filter(|r| r.t - t0 < revs * rev - 1e-9)
        .collect();
    let n = window.len() as f64;
    let power = window.iter().map(|r| r.spindle_power).sum::<f64>() / n;
    let torque = window.iter().map(|r| r.spindle_torque).sum::<f64>() / n;
    let (ap, ae, r) = (2e-3, 5e-3, 5e-3);
    let vf = 0.1e-3 * 2.0 * 11250.0 / 60.0;
    let (ktc, kte) = (733.5e6, 13.0e3);
    let beta = 30f64.to_radians();
    let shear = ktc * ap * ae * vf;
    let edge = kte * ap / beta.cos() * r * omega * 2.0 * std::f64::consts::FRAC_PI_2
        / std::f64::consts::TAU;
    let expected = shear + edge;
    println!(
        "{revs} revolutions: mean power {power:.2} W (closed form {expected:.2} W: shear {shear:.2}, edge \
         {edge:.2}), torque {torque:.4} N·m"
    );
    assert!(
        (power - expected).abs() < 0.01 * expected,
        "mean spindle power {power} W, closed form {expected} W"
    );
    assert!((torque * omega - power).abs() < 1e-9 * power.abs());
    // Every step's power is the torque at the spindle speed, and the cut never drives the spindle.
    for r in &recs {
        assert!((r.spindle_power - r.spindle_torque * omega).abs() <= 1e-9 * r.spindle_power.abs());
        assert!(
            r.spindle_torque >= -1e-9,
            "{} N·m at t = {}",
            r.spindle_torque,
            r.t
        );
    }
}
