//! Pins the analytic engine's engagement: per-tooth chip load proportional to the preceding pitch
//! (190/180, 170/180), h = f_z·sin φ with φ from the element geometry, zero force outside the box, force growing
//! through entry, and frame covariance (the whole case rotated so that the tool axis is horizontal).

mod common;

use std::f64::consts::PI;

use common::*;
use cutter_proc::{paper_case, AnalyticEngine, CutterEngine, StockBox};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

const AP: f64 = 2e-3;
const FZ: f64 = 1e-4;

fn engine(stock: StockBox) -> AnalyticEngine {
    let c = paper_case();
    AnalyticEngine::new(c.tool, c.coefficients, c.parameters, stock).unwrap()
}

fn feed_speed() -> f64 {
    FZ * 2.0 * paper_case().parameters.spindle_speed / (2.0 * PI)
}

#[test]
fn chip_per_tooth_follows_preceding_pitch() {
    // slot (full immersion) so that every flute reaches φ = 90°
    let stock = StockBox::new([-1.0, -1.0, -AP], [1.0, 1.0, 0.0]).unwrap();
    let mut eng = engine(stock);
    let period = paper_case().parameters.revolution_period();
    let m = 7200;
    eng.reset(period / m as f64);
    let v = Vector3::new(feed_speed(), 0.0, 0.0);
    let ns = eng.model().n_slices();
    let mut hmax = [0.0f64; 2];
    for i in 0..m {
        let t = (i as f64 + 0.5) * period / m as f64;
        let st = state(t, v * t + Vector3::new(0.0, 0.0, -AP), down(), v);
        eng.step(&st).unwrap();
        for j in 0..2 {
            for k in 0..ns {
                let h = eng.chip_thickness()[j * ns + k];
                // independent check of h = f_z,j·sin φ: φ from the element's world position relative to the
                // axis, feed along +X, so sin φ = (x_elem − x_axis)/R
                let theta = eng.element_angles()[j * ns + k];
                let p = st.pose
                    * Point3::new(
                        0.005 * theta.cos(),
                        0.005 * theta.sin(),
                        -eng.model().slice_height(k),
                    );
                let sin_phi = (p.x - st.pose.translation.vector.x) / 0.005;
                let fz_j = FZ * [170.0, 190.0][j] / 180.0;
                let expect = if sin_phi > 0.0 { fz_j * sin_phi } else { 0.0 };
                assert!(
                    (h - expect).abs() < 1e-12,
                    "flute {j} slice {k}: {h} vs {expect}"
                );
                hmax[j] = hmax[j].max(h);
            }
        }
    }
    println!("max chip per tooth: {:?} (nominal f_z {FZ})", hmax);
    assert!((hmax[0] / FZ - 170.0 / 180.0).abs() < 1e-4);
    assert!((hmax[1] / FZ - 190.0 / 180.0).abs() < 1e-4);
}

#[test]
fn no_force_outside_the_box() {
    let stock = StockBox::new([0.0, 0.0, -0.02], [0.1, 0.05, 0.0]).unwrap();
    let mut eng = engine(stock);
    eng.reset(1e-4);
    let v = Vector3::new(feed_speed(), 0.0, 0.0);
    // centre 0.1 mm beyond the tool radius in front of the box, above it, and beside it
    for tip in [
        Vector3::new(-0.0051, 0.025, -AP),
        Vector3::new(0.05, 0.025, 1e-4),
        Vector3::new(0.05, -0.0051, -AP),
    ] {
        for i in 0..200 {
            let r = eng.step(&state(i as f64 * 1e-4, tip, down(), v)).unwrap();
            assert_eq!(r.force, Vector3::zeros());
            assert_eq!(r.moment, Vector3::zeros());
            assert!(!r.in_cut);
            assert_eq!(r.removed_volume, 0.0);
        }
    }
}

#[test]
fn force_grows_through_entry_then_settles() {
    // half-immersion up-milling entering the front face x = 0 of the box
    let stock = StockBox::new([0.0, 0.025, -0.02], [0.1, 0.05, 0.0]).unwrap();
    let mut eng = engine(stock);
    let dt = 1e-4;
    eng.reset(dt);
    let vf = feed_speed();
    let v = Vector3::new(vf, 0.0, 0.0);
    let period = paper_case().parameters.revolution_period();
    let x0 = -0.0055;
    let steps_per_rev = (period / dt).round() as usize;
    let n_rev = ((0.0055 + 0.002) / (vf * period)) as usize;
    let mut means = Vec::new();
    let mut volumes = Vec::new();
    let mut first_contact = None;
    let mut n = 0usize;
    for _ in 0..n_rev {
        let (mut f, mut vol) = (0.0, 0.0);
        for _ in 0..steps_per_rev {
            let t = n as f64 * dt;
            let tip = Vector3::new(x0 + vf * t, 0.025, -AP);
            let r = eng.step(&state(t, tip, down(), v)).unwrap();
            if r.in_cut && first_contact.is_none() {
                first_contact = Some(tip.x);
            }
            f += r.force.norm();
            vol += r.removed_volume;
            n += 1;
        }
        means.push(f / steps_per_rev as f64);
        volumes.push(vol);
    }
    let xc = first_contact.unwrap();
    println!("first contact at centre x = {xc:.6} m; mean |F| per revolution: {means:.2?}");
    // contact cannot start before the tool radius reaches the face, and starts within one revolution of feed
    assert!(xc >= -0.005 && xc < -0.005 + vf * period + 1e-9);
    // growing engagement: the per-revolution removed volume is non-decreasing, the mean force grows overall
    for w in volumes.windows(2) {
        assert!(
            w[1] >= w[0] * (1.0 - 1e-9),
            "removed volume decreased: {volumes:?}"
        );
    }
    let full = *means.last().unwrap();
    assert!(means[1] < 0.5 * full && means[means.len() / 2] < full);
    // after full engagement (centre past the face) the rate is the steady ae·ap·vf
    let steady = volumes.last().unwrap() / (steps_per_rev as f64 * dt);
    let expect = 0.005 * AP * vf;
    assert!(
        (steady / expect - 1.0).abs() < 1e-3,
        "steady MRR {steady} vs ae·ap·vf {expect}"
    );
}

#[test]
fn rotated_case_gives_rotated_wrench() {
    let stock = StockBox::new([-1.0, 0.02, -AP], [1.0, 0.07, 0.0]).unwrap();
    // Q: 90° about world Y — the tool axis becomes horizontal (z_tcp = −Z → −X); boxes stay axis-aligned
    let q = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), PI / 2.0);
    let a = q * Point3::from(stock.min);
    let b = q * Point3::from(stock.max);
    let rstock = StockBox::new(
        [a.x.min(b.x), a.y.min(b.y), a.z.min(b.z)],
        [a.x.max(b.x), a.y.max(b.y), a.z.max(b.z)],
    )
    .unwrap();
    let mut e1 = engine(stock);
    let mut e2 = engine(rstock);
    e1.reset(1e-4);
    e2.reset(1e-4);
    let v = Vector3::new(feed_speed(), 0.0, 1e-3);
    let w = Vector3::new(0.0, 0.3, 0.1);
    for i in 0..300 {
        let t = i as f64 * 1.37e-5;
        let mut s1 = state(t, Vector3::new(v.x * t, 0.02, -AP), down(), v);
        s1.angular_velocity = w;
        let s2 = cutter_proc::ToolState {
            time: t,
            pose: Isometry3::from_parts(
                Translation3::from(q * s1.pose.translation.vector),
                q * s1.pose.rotation,
            ),
            linear_velocity: q * v,
            angular_velocity: q * w,
            tool: 0,
            spindle_speed: None,
        };
        let r1 = e1.step(&s1).unwrap();
        let r2 = e2.step(&s2).unwrap();
        assert!((r2.force - q * r1.force).norm() <= 1e-9 * (1.0 + r1.force.norm()));
        assert!((r2.moment - q * r1.moment).norm() <= 1e-9 * (1.0 + r1.moment.norm()));
        assert!(
            (r2.removed_volume - r1.removed_volume).abs() <= 1e-9 * r1.removed_volume.max(1e-20)
        );
        if i == 150 {
            assert!(r1.in_cut && r1.force.norm() > 10.0);
            // horizontal tool: the force along the tool axis (now world X) is the axial one
            let axis2 = s2.pose.rotation * Vector3::z();
            assert!((axis2 - Vector3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
            assert!(
                (r2.force.dot(&axis2) - r1.force.dot(&(s1.pose.rotation * Vector3::z()))).abs()
                    < 1e-9
            );
        }
    }
}
