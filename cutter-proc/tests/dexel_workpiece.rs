//! Pins the tri-dexel workpiece beyond the straight pass: (f) a sideways offset δ of the path changes the
//! radial depth and the force as the closed form for the new immersion predicts (including an offset made
//! mid-pass, as a deflection would), the machined surface (STL) bounds exactly the dexel volume, the engine is
//! frame-covariant (horizontal tool = the vertical case rotated), and a tool tilted by 10° leaves the inclined
//! wall of the tilted cylinder, removes its projected area and cuts like the analytic tilted geometry.

mod common;

use std::f64::consts::PI;

use common::*;
use cutter_proc::dexel::stl::StlFrame;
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
    let tris = w.surface_triangles(&StlFrame::world_m());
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
    w.write_stl(&path, &StlFrame::world_m()).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    std::fs::remove_file(&path).unwrap();
    assert_eq!(bytes.len() as u64, 84 + 50 * tris.len() as u64);
    // streamed: the count written over its placeholder, then surface_triangles' triangles in their order
    assert_eq!(
        u32::from_le_bytes(bytes[80..84].try_into().unwrap()) as usize,
        tris.len()
    );
    for (k, t) in tris.iter().enumerate() {
        let rec = &bytes[84 + 50 * k..84 + 50 * (k + 1)];
        for (c, x) in t.iter().flatten().enumerate() {
            assert_eq!(
                rec[4 * c..4 * c + 4],
                x.to_le_bytes(),
                "triangle {k}, value {c}"
            );
        }
        assert_eq!(rec[48..], [0, 0]);
    }
    // into a stream that already holds bytes: the count lands after this surface's own header, and the stream
    // ends after its last triangle
    let mut cur = std::io::Cursor::new(vec![7u8; 5]);
    cur.set_position(5);
    w.write_stl_to(&mut cur, &StlFrame::world_m()).unwrap();
    assert_eq!(cur.position() as usize, 5 + bytes.len());
    assert_eq!(cur.get_ref()[..5], [7u8; 5]);
    assert_eq!(&cur.get_ref()[5..], &bytes[..]);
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
            tool: 0,
            spindle_speed: None,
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

/// Area of the convex polygon `poly` (y, z vertices, counter-clockwise or not) clipped to the rectangle
/// [y0, y1] × [z0, z1] (Sutherland–Hodgman, then the shoelace formula).
fn clipped_area(poly: &[[f64; 2]], y0: f64, y1: f64, z0: f64, z1: f64) -> f64 {
    let mut pts = poly.to_vec();
    // half-planes c·p ≥ d as (axis, sign, bound)
    for (ax, sg, bd) in [(0, 1.0, y0), (0, -1.0, -y1), (1, 1.0, z0), (1, -1.0, -z1)] {
        let inside = |p: &[f64; 2]| sg * p[ax] >= bd;
        let mut out = Vec::new();
        for i in 0..pts.len() {
            let (p, q) = (pts[i], pts[(i + 1) % pts.len()]);
            if inside(&p) {
                out.push(p);
            }
            if inside(&p) != inside(&q) {
                let t = (bd - sg * p[ax]) / (sg * (q[ax] - p[ax]));
                out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
            }
        }
        pts = out;
    }
    let n = pts.len();
    0.5 * (0..n)
        .map(|i| pts[i][0] * pts[(i + 1) % n][1] - pts[(i + 1) % n][0] * pts[i][1])
        .sum::<f64>()
        .abs()
}

#[test]
fn tilted_tool_leaves_an_inclined_wall_and_cuts_as_the_tilted_geometry() {
    // half-immersion up-milling (material y ≥ 0) with the tool tilted by γ = 10° about the feed direction x:
    // tool axis (spindle → tip) â = (0, sin γ, −cos γ). The slices are 0.125 mm over 3 mm (the engaged part of
    // the tilted tool reaches u = (ap + R sin γ)/cos γ = 2.91 mm above the tip).
    let gamma = 10f64.to_radians();
    let stock = StockBox::new([0.0, 0.0, -0.004], [0.015, 0.008, 0.0]).unwrap();
    let c = paper_case();
    let params = cutter_proc::CuttingParameters {
        sliced_height: 3e-3,
        axial_slices: 24,
        ..c.parameters
    };
    let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), gamma) * down();
    let axis = rot * Vector3::z();
    assert!((axis - Vector3::new(0.0, gamma.sin(), -gamma.cos())).norm() < 1e-12);
    let mk = |tilted: bool| {
        let mut d = DexelEngine::new(
            c.tool.clone(),
            c.coefficients,
            params,
            stock,
            DexelParameters::default(),
        )
        .unwrap();
        let mut a = cutter_proc::AnalyticEngine::new(c.tool.clone(), c.coefficients, params, stock)
            .unwrap();
        d.reset(1e-4);
        a.reset(1e-4);
        (d, a, if tilted { rot } else { down() })
    };
    let x0 = -0.0052;
    let vx = vf();
    let n = ((0.008 - x0) / (vx * 1e-4)) as usize;
    let window = 160; // 3 revolutions
    let mut res = Vec::new();
    for tilted in [false, true] {
        let (mut dex, mut ana, q) = mk(tilted);
        let (mut fd, mut fa, mut vol) = (Vector3::zeros(), Vector3::zeros(), 0.0);
        for i in 0..n {
            let t = i as f64 * 1e-4;
            let st = state(
                t,
                Vector3::new(x0 + vx * t, 0.0, -AP),
                q,
                Vector3::new(vx, 0.0, 0.0),
            );
            let rd = dex.step(&st).unwrap();
            if i >= n - window {
                fd += rd.force / window as f64;
                fa += ana.step(&st).unwrap().force / window as f64;
                vol += rd.removed_volume;
            }
        }
        assert_eq!(dex.deep_material_hits(), 0);
        res.push((fd, fa, vol, dex));
    }
    let (f0, _, _, _) = &res[0];
    let (f1, fa1, v1, dex) = &res[1];
    // (i) forces: the analytic engine's tilted element positions and box membership (h = f_z sin φ is exact
    // for a tilted tool whose axis is perpendicular to the feed) — an independent model of the same geometry;
    // the tilt changes the force by much more than the tolerance
    println!(
        "straight: F {:.2?}; tilted {:.0}°: dexel F {:.2?}, analytic {:.2?}",
        f0.as_slice(),
        gamma.to_degrees(),
        f1.as_slice(),
        fa1.as_slice()
    );
    assert!((f1 - f0).norm() > 0.08 * f0.norm());
    for i in 0..3 {
        assert!(
            (f1[i] - fa1[i]).abs() <= 0.02 * fa1.norm(),
            "component {i}: {f1:?} vs {fa1:?}"
        );
    }
    // (ii) removed volume: the tool swept along x removes, per unit length, the material part of its
    // projection on the (y, z) plane, the 2R × L rectangle along the tilted axis
    let (r, len) = (c.tool.radius(), c.tool.flute_length);
    let (a2, n2) = ([gamma.sin(), -gamma.cos()], [gamma.cos(), gamma.sin()]);
    let corner = |u: f64, sgn: f64| {
        [
            -u * a2[0] + sgn * r * n2[0],
            -AP - u * a2[1] + sgn * r * n2[1],
        ]
    };
    let rect = [
        corner(0.0, 1.0),
        corner(len, 1.0),
        corner(len, -1.0),
        corner(0.0, -1.0),
    ];
    let area = clipped_area(&rect, 0.0, 0.008, -0.004, 0.0);
    let vol_geo = area * vx * window as f64 * 1e-4;
    let area_straight = r * AP;
    println!(
        "removed {v1:.4e} vs projection {vol_geo:.4e} (area {:.4} mm², untilted {:.4} mm²)",
        area * 1e6,
        area_straight * 1e6
    );
    assert!((area / area_straight - 1.0).abs() > 0.05);
    assert!((v1 / vol_geo - 1.0).abs() < 0.01);
    // (iii) the wall and floor: every x-ray (y, z) behind the tool (x = 2.5 mm, passed by the whole tool) is
    // empty there exactly when (y, z) lies in that rectangle, i.e. the wall is inclined by γ
    let w = dex.workpiece();
    let gx = w.grid(0);
    let (mut checked, mut wrong) = (0, 0);
    for i2 in 0..gx.counts[1] {
        for i1 in 0..gx.counts[0] {
            let (y, z) = (w.cell_centre(1, i1), w.cell_centre(2, i2));
            // signed distance to the rectangle's long sides (the end at u = L is far above the stock)
            let dy = y;
            let dz = z + AP;
            let across = (dy * n2[0] + dz * n2[1]).abs() - r;
            let along = -(dy * a2[0] + dz * a2[1]);
            let dist = across.max(-along);
            if dist.abs() < 2e-6 {
                continue;
            }
            checked += 1;
            let empty = gx.ray(i1, i2).containing(0.0025).is_none();
            if empty != (dist < 0.0) {
                wrong += 1;
            }
        }
    }
    println!("{checked} x-rays checked against the tilted projection, {wrong} wrong");
    assert!(checked > 700);
    assert_eq!(wrong, 0);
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

#[test]
fn floor_of_a_previous_pass_between_rows_bounds_the_engagement() {
    // pass 1 at depth 1.09 mm leaves its floor at z = −1.09 mm, inside the cell [−1.2, −1.0] mm of the rows
    // along x and y (which keep the row z = −1.1 mm: their floor is the cell boundary −1.0 mm); pass 2 along the
    // same path at ap = 2 mm then meets material over 0.91 mm only: slices k ≤ 6 whole and slice 7
    // (u ∈ [0.875, 1.0] mm, next to the row −1.1) by the 0.035 mm of it below that floor (the column along z
    // knows it exactly), so the force is the closed form's at 0.91 mm
    let stock = StockBox::new([0.0, 0.0, -0.004], [0.016, 0.008, 0.0]).unwrap();
    let mut eng = dexel(stock);
    eng.reset(1e-4);
    let vx = vf();
    let x0 = -0.0052;
    let x_end = 0.016 + 0.0055;
    let n1 = ((x_end - x0) / (vx * 1e-4)) as usize;
    for i in 0..n1 {
        let t = i as f64 * 1e-4;
        eng.step(&state(
            t,
            Vector3::new(x0 + vx * t, 0.0, -1.09e-3),
            down(),
            Vector3::new(vx, 0.0, 0.0),
        ))
        .unwrap();
    }
    // back through the air to the start (up, across, down: no step crosses the stock), then pass 2
    let v = Vector3::new(vx, 0.0, 0.0);
    let mut t1 = n1 as f64 * 1e-4;
    for p in [
        Vector3::new(x_end, 0.0, 0.025),
        Vector3::new(x0, 0.0, 0.025),
    ] {
        let r = eng.step(&state(t1, p, down(), v)).unwrap();
        assert!(!r.in_cut && r.removed_volume == 0.0);
        t1 += 1e-4;
    }
    let n2 = ((0.010 - x0) / (vx * 1e-4)) as usize;
    let window = 160;
    let mut f = Vector3::zeros();
    for i in 0..n2 {
        let t = t1 + i as f64 * 1e-4;
        let r = eng
            .step(&state(
                t,
                Vector3::new(x0 + vx * i as f64 * 1e-4, 0.0, -AP),
                down(),
                Vector3::new(vx, 0.0, 0.0),
            ))
            .unwrap();
        if i >= n2 - window {
            f += r.force / window as f64;
        }
    }
    let k = paper_case().coefficients;
    let (cf, _) = closed_form_mean(
        &k,
        0.0,
        PI / 2.0,
        AP - 1.09e-3,
        2.0 * FZ,
        2,
        R,
        30f64.to_radians(),
    );
    println!(
        "pass 2 over the floor of pass 1: F {:.2?} vs closed form at 0.91 mm {:.2?}",
        f.as_slice(),
        cf.as_slice()
    );
    assert_eq!(eng.deep_material_hits(), 0);
    for i in 0..3 {
        assert!(
            (f[i] - cf[i]).abs() <= 0.02 * cf[i].abs(),
            "component {i}: {f:?} vs {cf:?}"
        );
    }
}

#[test]
fn diagnostics_report_unsliced_cuts_and_a_start_inside_the_stock() {
    // sliced band 1 mm for ap = 2 mm: about half the material is removed above the band, without force; the
    // counters reach the binary through `CutterEngine::diagnostics` (warned by `node::warn_diagnostics`)
    let stock = StockBox::new([0.0, 0.0, -0.004], [0.012, 0.008, 0.0]).unwrap();
    let c = paper_case();
    let params = cutter_proc::CuttingParameters {
        sliced_height: 1e-3,
        axial_slices: 8,
        ..c.parameters
    };
    let mut eng = DexelEngine::new(
        c.tool.clone(),
        c.coefficients,
        params,
        stock,
        DexelParameters::default(),
    )
    .unwrap();
    let x0 = -0.0052;
    let n = ((0.006 - x0) / (vf() * 1e-4)) as usize;
    eng.reset(1e-4);
    let mut removed = 0.0;
    for i in 0..n {
        let t = i as f64 * 1e-4;
        let st = state(
            t,
            Vector3::new(x0 + vf() * t, 0.0, -AP),
            down(),
            Vector3::new(vf(), 0.0, 0.0),
        );
        removed += eng.step(&st).unwrap().removed_volume;
    }
    let d = cutter_proc::node::warn_diagnostics(&eng, &Default::default(), 1);
    println!(
        "removed {removed:.4e} m³, above the band {:.4e} m³",
        d.unsliced_removed_volume
    );
    assert_eq!(d.deep_material_hits, 0);
    assert!((d.unsliced_removed_volume / removed - 0.5).abs() < 0.02);
    assert_eq!(eng.diagnostics(), d);
    // the tool appearing in the middle of the stock: material across the whole tool, deeper than the band
    let mut eng = dexel(stock);
    eng.reset(1e-4);
    let st = state(
        0.0,
        Vector3::new(0.006, 0.004, -AP),
        down(),
        Vector3::new(vf(), 0.0, 0.0),
    );
    eng.step(&st).unwrap();
    let d = eng.diagnostics();
    assert!(d.deep_material_hits > 0 && !d.is_clean(), "{d:?}");
    eng.reset(1e-4);
    assert!(eng.diagnostics().is_clean());
}
