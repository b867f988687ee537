//! A stock given as a closed STL mesh (`[stock] stl`, placed by `stl_origin_mm` / `stl_rpy_deg`): the same
//! milling forces as the equivalent box stock (within 1 %) over a whole co-simulation (flexible robot, dexel
//! cutter, in-process transport), and a mesh that is not closed refused by the cutter's own check, naming the key
//! and the open edge.

use std::path::{Path, PathBuf};

use cosim_tests::*;
use nalgebra::Vector3;

/// The short job's stock box as an ASCII STL in a local frame rotated by 90° about z (local x = world y, local
/// y = −world x): each face split into 4 triangles about its centre. `skip` leaves out one triangle.
fn box_stl(skip: Option<usize>) -> String {
    // Local box: x ∈ [−50, 0], y ∈ [0, 6], z ∈ [0, 22] mm.
    let (lo, hi) = ([-50.0, 0.0, 0.0], [0.0, 6.0, 22.0]);
    let corner = |i: usize| -> [f64; 3] {
        std::array::from_fn(|k| if i >> k & 1 == 1 { hi[k] } else { lo[k] })
    };
    // Faces as corner indices, counter-clockwise seen from outside.
    let faces = [
        [0, 2, 3, 1], // z = lo
        [4, 5, 7, 6], // z = hi
        [0, 1, 5, 4], // y = lo
        [2, 6, 7, 3], // y = hi
        [0, 4, 6, 2], // x = lo
        [1, 3, 7, 5], // x = hi
    ];
    let mut tris = Vec::new();
    for f in faces {
        let p: Vec<[f64; 3]> = f.iter().map(|&i| corner(i)).collect();
        let c: [f64; 3] = std::array::from_fn(|k| p.iter().map(|v| v[k]).sum::<f64>() / 4.0);
        for e in 0..4 {
            tris.push([p[e], p[(e + 1) % 4], c]);
        }
    }
    let mut s = String::from("solid blank\n");
    for (i, t) in tris.iter().enumerate() {
        if Some(i) == skip {
            continue;
        }
        s.push_str("  facet normal 0 0 0\n    outer loop\n");
        for v in t {
            s.push_str(&format!("      vertex {} {} {}\n", v[0], v[1], v[2]));
        }
        s.push_str("    endloop\n  endfacet\n");
    }
    s.push_str("endsolid blank\n");
    s
}

/// The short job with its stock as `blank.stl` (written next to it) instead of the box.
fn mesh_job(dir: &Path, stl: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("blank.stl"), stl).unwrap();
    let text = std::fs::read_to_string(job("tests/jobs/short.toml")).unwrap();
    let text = text
        .replace(
            "min_mm = [1457.44, -50.0, 284.07]",
            "stl = \"blank.stl\"\nstl_origin_mm = [1463.44, 0.0, 284.07]\nstl_rpy_deg = [0.0, 0.0, 90.0]",
        )
        .replace("max_mm = [1463.44, 0.0, 306.07]\n", "");
    assert!(text.contains("stl = "), "the short job's stock box moved");
    let p = dir.join("job.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Mean force over the in-cut steps of the initial run, and their count.
fn mean_cut_force(job_path: &Path, out: &Path) -> (Vector3<f64>, usize) {
    let mut set = InprocSet::start(job_path, "flexible", "dexel").unwrap();
    let params = optimiser_proc::workflow::WorkflowParams::from_job(&set.job);
    let traj = set.trajectory.clone();
    let sim = {
        let mut wf = set.workflow(out, params);
        wf.initial(&traj).unwrap()
    };
    set.finish().unwrap();
    let recs = sim.records().unwrap();
    let cut: Vec<_> = recs.iter().filter(|r| r.in_cut).collect();
    (
        cut.iter().map(|r| r.force).sum::<Vector3<f64>>() / cut.len() as f64,
        cut.len(),
    )
}

#[test]
fn mesh_stock_cuts_as_the_equivalent_box() {
    let dir = scratch("mesh-job");
    let mesh = mesh_job(&dir, &box_stl(None));
    let (fb, nb) = mean_cut_force(&job("tests/jobs/short.toml"), &dir.join("box"));
    let (fm, nm) = mean_cut_force(&mesh, &dir.join("mesh"));
    println!(
        "box stock: mean F {fb:.3?} N over {nb} steps; mesh stock: {fm:.3?} N over {nm} steps"
    );
    assert!(nb > 900, "{nb} steps in cut");
    assert!(
        (fm - fb).norm() <= 0.01 * fb.norm(),
        "mesh {fm:?} vs box {fb:?}"
    );
    assert!(
        (nm as f64 / nb as f64 - 1.0).abs() < 0.01,
        "{nm} vs {nb} steps in cut"
    );
}

#[test]
fn open_mesh_is_refused_by_the_cutter_check() {
    let dir = scratch("mesh-open");
    let p = mesh_job(&dir, &box_stl(Some(5)));
    let (job, src) = job::Job::load(&p).unwrap();
    let e = cutter_proc::checks::check_job(&job, &src)
        .unwrap_err()
        .to_string();
    let line = src
        .text
        .lines()
        .position(|l| l.starts_with("stl ="))
        .unwrap()
        + 1;
    assert!(e.contains(&format!("job.toml:{line}: stock.stl")), "{e}");
    assert!(e.contains("edge"), "{e}");
    // A missing file is refused at load, at its key.
    std::fs::remove_file(dir.join("blank.stl")).unwrap();
    let e = job::Job::load(&p).unwrap_err().to_string();
    assert!(e.contains(&format!("job.toml:{line}: stock.stl")), "{e}");
}
