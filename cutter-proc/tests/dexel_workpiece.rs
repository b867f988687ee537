//! Pins the tri-dexel workpiece beyond the straight pass: (f) a sideways offset δ of the path changes the
//! radial depth and the force as the closed form for the new immersion predicts (including an offset made
//! mid-pass, as a deflection would), the machined surface (STL) bounds exactly the dexel volume, the engine is
//! frame-covariant (horizontal tool = the vertical case rotated), and a small tilt is swept consistently.

mod common;

use std::f64::consts::PI;

use common::*;
use cutter_proc::{paper_case, CutterEngine, DexelEngine, DexelParameters, StockBox, ToolState};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

const AP: f64 = 2e-3;
const FZ: f64 = 1e-4;
const R: f64 = 5e-3;

fn dexel(stock: StockBox) -> DexelEngine {
    let c = paper_case();
    DexelEngine::new(
        c.tool,
        c.coefficients,
        c.parameters,
        stock,
        DexelParameters::default(),
    )
    .unwrap()
}

fn vf() -> f64 {
    2.0 * FZ * paper_case().parameters.spindle_speed / (2.0 * PI)
}

/// Mean force and removed volume over `n` steps (1e-4 s) of a straight feed along +x at lateral position
/// y(x) = `y_of_x(x)`, from `x0`, recording over the last `window` steps.
fn run(
    eng: &mut DexelEngine,
    x0: f64,
    n: usize,
    window: usize,
    y_of_x: &dyn Fn(f64) -> f64,
) -> (Vector3<f64>, f64) {
    let dt = 1e-4;
    eng.reset(dt);
    let vx = vf();
    let (mut f, mut vol) = (Vector3::zeros(), 0.0);
    for i in 0..n {
        let t = i as f64 * dt;
        let x = x0 + vx * t;
        let y = y_of_x(x);
        let vy = (y_of_x(x + 1e-7) - y_of_x(x - 1e-7)) / 2e-7 * vx;
        let r = eng
            .step(&state(
                t,
                Vector3::new(x, y, -AP),
                down(),
                Vector3::new(vx, vy, 0.0),
            ))
            .unwrap();
        if i >= n - window {
            f += r.force / window as f64;
            vol += r.removed_volume;
        }
    }
    assert_eq!(eng.deep_material_hits(), 0);
    (f, vol)
}

#[test]
fn sideways_offset_changes_radial_depth_and_force() {
    // the window ends with the centre at x = 10 mm, the tool front 4 mm before the exit face x = 16 mm
    let stock = StockBox::new([0.0, 0.0, -0.004], [0.016, 0.008, 0.0]).unwrap();
    let x0 = -0.0052;
    let n = ((0.010 - x0) / (vf() * 1e-4)) as usize;
    let window = 160; // 3 revolutions
    let k = paper_case().coefficients;
    let mut results = Vec::new();
    for delta in [-1e-3, 0.0, 1e-3] {
        // (i) the whole path offset by δ (up-milling, material y ≥ 0, centre at y = δ: ae = R + δ)
        let mut eng = dexel(stock);
        let (f, vol) = run(&mut eng, x0, n, window, &|_| delta);
        // (ii) nominal path, then a lateral shift by δ over 1 mm of feed at x = 4 mm (as a deflection would)
        let mut eng2 = dexel(stock);
        let (f2, vol2) = run(&mut eng2, x0, n, window, &|x| {
            delta * ((x - 0.004) / 0.001).clamp(0.0, 1.0)
        });
        // closed form: the edge point y = δ + R cos φ is in the material for φ ≤ acos(−δ/R)
        let phi_ex = (-delta / R).acos();
        let (cf, _) = closed_form_mean(&k, 0.0, phi_ex, AP, 2.0 * FZ, 2, R, 30f64.to_radians());
        let vol_cf = (R + delta) * AP * vf() * window as f64 * 1e-4;
        println!(
            "δ = {:+.1} mm: ae = {:.1} mm; mean F {:.2?} (shifted mid-pass {:.2?}) vs closed form {:.2?}; \
             removed {:.4e} / {:.4e} vs {:.4e}",
            delta * 1e3,
            (R + delta) * 1e3,
            f.as_slice(),
            f2.as_slice(),
            cf.as_slice(),
            vol,
            vol2,
            vol_cf
        );
        for (ff, vv) in [(f, vol), (f2, vol2)] {
            for i in 0..3 {
                assert!(
                    (ff[i] - cf[i]).abs() <= 0.02 * cf.norm(),
                    "δ = {delta}: component {i}: {ff:?} vs {cf:?}"
                );
            }
            assert!(
                (vv / vol_cf - 1.0).abs() < 0.01,
                "δ = {delta}: removed {vv} vs {vol_cf}"
            );
        }
        results.push(f.norm());
    }
    // deeper radial engagement → larger force
    assert!(results[0] < results[1] && results[1] < results[2]);
}

#[test]
fn stl_surface_bounds_the_dexel_volume() {
    let stock = StockBox::new([0.0, 0.0, -0.004], [0.012, 0.008, 0.0]).unwrap();
    let mut eng = dexel(stock);
    let x0 = -0.0052;
    let n = ((0.006 - x0) / (vf() * 1e-4)) as usize;
    run(&mut eng, x0, n, 1, &|_| 0.0);
    let w = eng.workpiece();
    let tris = w.surface_triangles();
    // divergence theorem: V = Σ v0·(v1 × v2) / 6 over outward-oriented triangles
    let vol: f64 = tris
        .iter()
        .map(|t| {
            let v =
                |i: usize| Vector3::new(f64::from(t[i][0]), f64::from(t[i][1]), f64::from(t[i][2]));
            v(1).dot(&v(2).cross(&v(3))) / 6.0
        })
        .sum();
    let vz = w.volume(2);
    // removed so far: the slot of width R over the length the tool has fully passed, plus the entry crescent
    println!(
        "{} triangles; surface volume {vol:.6e}, z-dexel volume {vz:.6e}, box {:.6e}",
        tris.len(),
        stock.volume()
    );
    assert!((vol / vz - 1.0).abs() < 1e-5);
    assert!(vz < stock.volume() - 0.9 * R * AP * 0.006);
    let path = std::env::temp_dir().join(format!("cutter-proc-test-{}.stl", std::process::id()));
    w.write_stl(&path).unwrap();
    let len = std::fs::metadata(&path).unwrap().len();
    std::fs::remove_file(&path).unwrap();
    assert_eq!(len, 84 + 50 * tris.len() as u64);
}

#[test]
fn horizontal_tool_is_the_rotated_vertical_case() {
    let stock = StockBox::new([0.0, 0.0, -0.004], [0.012, 0.008, 0.0]).unwrap();
    let q = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), PI / 2.0);
    let a = q * Point3::from(stock.min);
    let b = q * Point3::from(stock.max);
    let rstock = StockBox::new(
        [a.x.min(b.x), a.y.min(b.y), a.z.min(b.z)],
        [a.x.max(b.x), a.y.max(b.y), a.z.max(b.z)],
    )
    .unwrap();
    let mut e1 = dexel(stock);
    let mut e2 = dexel(rstock);
    e1.reset(1e-4);
    e2.reset(1e-4);
    let vx = vf();
    let x0 = -0.0052;
    let mut worst: f64 = 0.0;
    let mut fmax: f64 = 0.0;
    for i in 0..((0.004 - x0) / (vx * 1e-4)) as usize {
        let t = i as f64 * 1e-4;
        let s1 = state(
            t,
            Vector3::new(x0 + vx * t, 0.0, -AP),
            down(),
            Vector3::new(vx, 0.0, 0.0),
        );
        let s2 = ToolState {
            time: t,
            pose: Isometry3::from_parts(
                Translation3::from(q * s1.pose.translation.vector),
                q * s1.pose.rotation,
            ),
            linear_velocity: q * s1.linear_velocity,
            angular_velocity: Vector3::zeros(),
        };
        let r1 = e1.step(&s1).unwrap();
        let r2 = e2.step(&s2).unwrap();
        worst = worst.max((r2.force - q * r1.force).norm());
        fmax = fmax.max(r1.force.norm());
        assert!((r2.removed_volume - r1.removed_volume).abs() <= 1e-3 * r1.removed_volume + 1e-15);
    }
    println!("largest |F_rot − Q·F| = {worst:.3e} N (max |F| = {fmax:.1} N)");
    // f32 dexel storage measured from the other side of the rotated box: equal up to rounding
    assert!(worst < 1e-3 * fmax);
    assert!((e2.workpiece().volume(0) - e1.workpiece().volume(2)).abs() < 1e-6 * stock.volume());
}

#[test]
fn small_tilt_is_swept_and_cuts_like_the_straight_tool() {
    let stock = StockBox::new([0.0, 0.0, -0.004], [0.015, 0.008, 0.0]).unwrap();
    let x0 = -0.0052;
    let n = ((0.008 - x0) / (vf() * 1e-4)) as usize;
    let mut straight = dexel(stock);
    let (f0, v0) = run(&mut straight, x0, n, 160, &|_| 0.0);
    // tool tilted by 0.5° about the feed direction, with a slow tilt oscillation (angular velocity)
    let mut tilted = dexel(stock);
    tilted.reset(1e-4);
    let vx = vf();
    let (mut f1, mut v1) = (Vector3::zeros(), 0.0);
    for i in 0..n {
        let t = i as f64 * 1e-4;
        let ang = 0.5f64.to_radians() * (1.0 + 0.2 * (20.0 * t).sin());
        let w = 0.5f64.to_radians() * 0.2 * 20.0 * (20.0 * t).cos();
        let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), ang) * down();
        let mut st = state(
            t,
            Vector3::new(x0 + vx * t, 0.0, -AP),
            rot,
            Vector3::new(vx, 0.0, 0.0),
        );
        st.angular_velocity = Vector3::new(w, 0.0, 0.0);
        let r = tilted.step(&st).unwrap();
        if i >= n - 160 {
            f1 += r.force / 160.0;
            v1 += r.removed_volume;
        }
    }
    println!(
        "straight: F {:.2?}, removed {v0:.4e}; tilted 0.5°: F {:.2?}, removed {v1:.4e}",
        f0.as_slice(),
        f1.as_slice()
    );
    assert_eq!(tilted.deep_material_hits(), 0);
    assert!((f1 - f0).norm() < 0.03 * f0.norm());
    assert!((v1 / v0 - 1.0).abs() < 0.02);
}

#[test]
fn unsupported_motions_are_errors_and_air_jumps_are_not() {
    let stock = StockBox::new([0.0, 0.0, -0.004], [0.012, 0.008, 0.0]).unwrap();
    let mut eng = dexel(stock);
    eng.reset(1e-4);
    let v = Vector3::new(vf(), 0.0, 0.0);
    // far approach then a 0.3 m jump through the air next to the stock: fine, nothing cut
    eng.step(&state(0.0, Vector3::new(-0.3, 0.0, -AP), down(), v))
        .unwrap();
    let r = eng
        .step(&state(1e-4, Vector3::new(-0.0055, 0.0, -AP), down(), v))
        .unwrap();
    assert!(!r.in_cut && r.removed_volume == 0.0);
    // a 30 mm jump through the stock in one step is too large to sweep (a 6 mm one is swept in sub-steps)
    let e = eng.step(&state(2e-4, Vector3::new(0.025, 0.0, -AP), down(), v));
    assert!(e.is_err(), "{e:?}");
    // tool axis 45° from every world axis direction it could be aligned with
    let tilt = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI / 4.0) * down();
    assert!(eng
        .step(&state(3e-4, Vector3::new(-0.01, 0.0, -AP), tilt, v))
        .is_err());
    // non-finite input; time going backwards
    assert!(eng
        .step(&state(4e-4, Vector3::new(f64::NAN, 0.0, -AP), down(), v))
        .is_err());
    eng.step(&state(5e-4, Vector3::new(-0.01, 0.0, -AP), down(), v))
        .unwrap();
    assert!(eng
        .step(&state(5e-4, Vector3::new(-0.01, 0.0, -AP), down(), v))
        .is_err());
}
