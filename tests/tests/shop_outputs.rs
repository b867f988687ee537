//! What the main run leaves in `results/` for the shop (issue 14), through the launcher on the short G-code job:
//! `part.stl`, the machined part (binary, closed and manifold: every edge of the file, vertices merged by
//! their coordinates, shared by exactly two triangles in opposite directions; in mm in the program frame: the
//! stock's box seen from the program origin), the corrected program, the final stage's TCP states it was
//! cut along, and `report.html` (self-contained, every figure inline).

use std::collections::HashMap;
use std::time::Duration;

use cosim_tests::*;

/// (triangles, edges not shared by exactly two opposite triangles, bounding box min and max).
fn stl_check(bytes: &[u8]) -> (usize, usize, [f32; 3], [f32; 3]) {
    assert!(bytes.len() > 84, "STL of {} bytes", bytes.len());
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
    assert_eq!(bytes.len(), 84 + 50 * n, "binary STL of {n} triangles");
    let mut ids: HashMap<[u8; 12], usize> = HashMap::new();
    let mut edges: HashMap<(usize, usize), usize> = HashMap::new();
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for k in 0..n {
        let o = 84 + 50 * k + 12;
        let mut v = [0usize; 3];
        for (i, id) in v.iter_mut().enumerate() {
            let raw: [u8; 12] = bytes[o + 12 * i..o + 12 * i + 12].try_into().unwrap();
            let m = ids.len();
            *id = *ids.entry(raw).or_insert(m);
            for a in 0..3 {
                let c = f32::from_le_bytes(raw[4 * a..4 * a + 4].try_into().unwrap());
                lo[a] = lo[a].min(c);
                hi[a] = hi[a].max(c);
            }
        }
        for i in 0..3 {
            *edges.entry((v[i], v[(i + 1) % 3])).or_default() += 1;
        }
    }
    let bad = edges
        .iter()
        .filter(|((a, b), m)| **m != 1 || edges.get(&(*b, *a)) != Some(&1))
        .count();
    (n, bad, lo, hi)
}

#[test]
fn results_hold_the_machined_part_as_a_closed_stl_in_mm_in_the_program_frame() {
    let out = scratch("shop-outputs");
    let o = launch(
        &job("tests/jobs/short-gcode.toml"),
        &out,
        &["--", "--until", "compensated"],
        Duration::from_secs(600),
    )
    .unwrap();
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    for f in [
        "corrected.nc",
        "final_tcp.csv",
        "final_forces.csv",
        "report.html",
        "robot/joints.csv",
        "robot/corrected.val3",
        "robot/corrected.mod",
    ] {
        assert!(out.join(f).is_file(), "{f} in results");
    }
    let (n, bad, lo, hi) = stl_check(&std::fs::read(out.join("part.stl")).unwrap());
    println!("part.stl: {n} triangles, {bad} bad edges, box {lo:?} … {hi:?} mm");
    assert!(n > 1000, "{n} triangles");
    assert_eq!(bad, 0, "watertight and manifold");
    // The stock [1457.44, 1463.44] × [−50, 0] × [284.07, 306.07] mm in the world, seen from the program origin
    // (1457.44, 0, 306.07) turned by 90° about z: program x = world y, program y = −(world x − 1457.44).
    for (v, w) in lo
        .iter()
        .chain(&hi)
        .zip([-50.0, -6.0, -22.0, 0.0, 0.0, 0.0])
    {
        assert!((v - w).abs() < 1e-3, "box {lo:?} {hi:?}");
    }
    // The report: self-contained, its figures inline (checked structurally here; rendered in a browser by
    // tests/report_browser.rs).
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let figures = html.matches("<figure>").count();
    assert!(figures >= 6, "{figures} figures");
    assert_eq!(html.matches("<svg").count(), figures, "every figure inline");
    assert_eq!(html.matches("<svg").count(), html.matches("</svg>").count());
    for bad in ["<script", "src=", "<img", "<link"] {
        assert!(!html.contains(bad), "self-contained: {bad}");
    }
    for t in [
        "id=\"stages\"",
        "id=\"sections\"",
        "id=\"lines\"",
        "compensated",
        "Milling force",
    ] {
        assert!(html.contains(t), "{t} in the report");
    }
    let _ = std::fs::remove_dir_all(&out);
}
