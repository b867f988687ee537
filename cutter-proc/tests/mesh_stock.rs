//! Stock given as a closed triangle mesh (STL), ray cast into the tri-dexel model (`dexel/mesh.rs`):
//! (a) a box written as 12 triangles (ASCII and binary STL) and a box whose faces are subdivided with vertices
//! and edges on the rays give exactly the intervals and volumes of `TriDexel::new` of the box;
//! (b) open, flipped, non-manifold, inside-out, degenerate and empty meshes, a truncated binary file, a bad
//! ASCII token, a missing file are refused with located messages;
//! (c) an L-shaped block and a box with a through-hole (also rotated and moved by the placement) have their
//! analytic volume within 1 % in every grid, and reset restores the mesh stock after a cut;
//! (d) a straight half-immersion pass through an L-shaped mesh stock (another bounding box, hence another cell
//! layout) gives the mean milling force of the same pass through the equivalent `StockBox` within 1 %.
//!
//! The meshes are built here independently of the library: the boundary faces of a set of filled cells of a
//! (non-uniform) grid, each split into two triangles counter-clockwise seen from outside.

mod common;

use std::collections::HashSet;
use std::f64::consts::PI;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use common::*;
use cutter_proc::dexel::TriDexel;
use cutter_proc::error::{EdgeFault, Mm};
use cutter_proc::{
    paper_case, CutterEngine, CutterError, DexelEngine, DexelParameters, MeshError, StockBox,
    TriangleMesh,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

type Tri = [Vector3<f64>; 3];

const SPACING: f64 = 0.2e-3;

/// Boundary surface of the filled cells of the grid with lines `lines` per axis (two triangles per face
/// between a filled and an empty cell, counter-clockwise seen from the empty side).
fn cell_surface(lines: &[Vec<f64>; 3], filled: &[[usize; 3]]) -> Vec<Tri> {
    let set: HashSet<[usize; 3]> = filled.iter().copied().collect();
    let mut tris = Vec::new();
    for &c in filled {
        for a in 0..3 {
            for up in [false, true] {
                let mut nb = c.map(|x| x as i64);
                nb[a] += if up { 1 } else { -1 };
                if nb.iter().all(|&x| x >= 0) && set.contains(&nb.map(|x| x as usize)) {
                    continue;
                }
                // (b, c) cyclic after a, so e_b × e_c = e_a
                let (b, cc) = ((a + 1) % 3, (a + 2) % 3);
                let ia = if up { c[a] + 1 } else { c[a] };
                let pos = |ib: usize, ic: usize| {
                    let mut p = [0.0; 3];
                    p[a] = lines[a][ia];
                    p[b] = lines[b][ib];
                    p[cc] = lines[cc][ic];
                    Vector3::from(p)
                };
                let q = [
                    pos(c[b], c[cc]),
                    pos(c[b] + 1, c[cc]),
                    pos(c[b] + 1, c[cc] + 1),
                    pos(c[b], c[cc] + 1),
                ];
                let q = if up { q } else { [q[0], q[3], q[2], q[1]] };
                tris.push([q[0], q[1], q[2]]);
                tris.push([q[0], q[2], q[3]]);
            }
        }
    }
    tris
}

/// The 12 triangles of a box.
fn box_tris(min: [f64; 3], max: [f64; 3]) -> Vec<Tri> {
    let lines = [0, 1, 2].map(|a| vec![min[a], max[a]]);
    cell_surface(&lines, &[[0, 0, 0]])
}

/// mm → m.
fn in_m(tris: &[Tri]) -> Vec<Tri> {
    tris.iter().map(|t| t.map(|p| p * 1e-3)).collect()
}

fn ascii_stl(tris: &[Tri]) -> String {
    let mut s = String::from("solid test box\n");
    for t in tris {
        s += "  facet normal 0 0 0\n    outer loop\n";
        for p in t {
            s += &format!("      vertex {} {} {}\n", p.x, p.y, p.z);
        }
        s += "    endloop\n  endfacet\n";
    }
    s + "endsolid test box\n"
}

fn binary_stl(tris: &[Tri]) -> Vec<u8> {
    // a header starting with "solid", as some exporters write: the length decides
    let mut b = vec![0u8; 80];
    b[..15].copy_from_slice(b"solid binary 1x");
    b.extend((tris.len() as u32).to_le_bytes());
    for t in tris {
        b.extend([0u8; 12]);
        for p in t {
            for c in p.iter() {
                b.extend((*c as f32).to_le_bytes());
            }
        }
        b.extend([0u8; 2]);
    }
    b
}

/// A unique temporary file holding `bytes` (removed on drop).
struct TempFile(PathBuf);
impl TempFile {
    fn new(tag: &str, bytes: &[u8]) -> Self {
        static N: AtomicUsize = AtomicUsize::new(0);
        let path = std::env::temp_dir().join(format!(
            "cutter-proc-mesh-{}-{}-{tag}.stl",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::write(&path, bytes).unwrap();
        Self(path)
    }
}
impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn read(tag: &str, bytes: &[u8], scale: f64) -> Result<TriangleMesh, MeshError> {
    let f = TempFile::new(tag, bytes);
    TriangleMesh::read_stl(&f.0, scale, &Isometry3::identity())
}

/// Every ray of every grid identical.
fn assert_same_rays(a: &TriDexel, b: &TriDexel, label: &str) {
    assert_eq!(a.counts(), b.counts(), "{label}: counts");
    assert_eq!(a.stock(), b.stock(), "{label}: box");
    for g in 0..3 {
        for (i, (ra, rb)) in a.grid(g).rays().iter().zip(b.grid(g).rays()).enumerate() {
            assert_eq!(ra.as_slice(), rb.as_slice(), "{label}: grid {g} ray {i}");
        }
        assert_eq!(a.volume(g), b.volume(g), "{label}: volume {g}");
    }
}

const BOX_MM: ([f64; 3], [f64; 3]) = ([0.0, 0.0, -4.0], [16.0, 8.0, 0.0]);

fn box_m() -> StockBox {
    StockBox::new(BOX_MM.0.map(|c| c * 1e-3), BOX_MM.1.map(|c| c * 1e-3)).unwrap()
}

#[test]
fn box_mesh_gives_the_box_rays_ascii_and_binary() {
    let tris = box_tris(BOX_MM.0, BOX_MM.1);
    assert_eq!(tris.len(), 12);
    let reference = TriDexel::new(box_m(), SPACING).unwrap();
    assert_eq!(reference.counts(), [80, 40, 20]);
    let ascii = read("ascii-box", ascii_stl(&tris).as_bytes(), 1e-3).unwrap();
    let binary = read("binary-box", &binary_stl(&tris), 1e-3).unwrap();
    for (mesh, label) in [(ascii, "ascii"), (binary, "binary")] {
        assert_eq!(mesh.len(), 12, "{label}");
        mesh.check_closed().unwrap();
        let v_mesh = mesh.signed_volume();
        assert!(
            (v_mesh / box_m().volume() - 1.0).abs() < 1e-12,
            "{label}: {v_mesh}"
        );
        let d = TriDexel::from_mesh(&mesh, SPACING).unwrap();
        assert!(!d.is_box_stock());
        assert_same_rays(&d, &reference, label);
        println!(
            "{label}: {} rays, volumes {:.6e} {:.6e} {:.6e} m³ = box {:.6e}",
            d.n_rays(),
            d.volume(0),
            d.volume(1),
            d.volume(2),
            box_m().volume()
        );
    }
}

#[test]
fn box_with_vertices_and_edges_on_the_rays_gives_the_box_rays() {
    // the faces subdivided along lines through cell centres: rays through edges and vertices of the top and
    // bottom faces (and, for the side faces, rays in the plane of a face edge-on); the tie-break must count
    // each crossing once
    let stock = box_m();
    let reference = TriDexel::new(stock, SPACING).unwrap();
    let lines = [0, 1, 2].map(|a| {
        let n = reference.counts()[a];
        let mut l = vec![stock.min[a]];
        l.extend((0..n).step_by(7).map(|i| reference.cell_centre(a, i)));
        l.push(reference.cell_centre(a, n - 1));
        l.push(stock.max[a]);
        l
    });
    let n = lines.each_ref().map(|l| l.len() - 1);
    let cells: Vec<[usize; 3]> = (0..n[0] * n[1] * n[2])
        .map(|m| [m % n[0], m / n[0] % n[1], m / (n[0] * n[1])])
        .collect();
    let tris = cell_surface(&lines, &cells);
    let mesh = TriangleMesh::from_triangles("subdivided box", tris);
    println!("subdivided box: {} triangles", mesh.len());
    let d = TriDexel::from_mesh(&mesh, SPACING).unwrap();
    assert_same_rays(&d, &reference, "subdivided");
    // the same surface moved by a placement through the ASCII reader (file in mm), as one more check of the
    // reader: within f32 rounding of the file the volume is the box's
    let file_tris: Vec<Tri> = mesh
        .triangles()
        .iter()
        .map(|t| t.map(|p| p * 1e3))
        .collect();
    let placement = Isometry3::from_parts(
        Translation3::new(0.1, -0.05, 0.2),
        UnitQuaternion::identity(),
    );
    let f = TempFile::new("subdivided", ascii_stl(&file_tris).as_bytes());
    let moved = TriangleMesh::read_stl(&f.0, 1e-3, &placement).unwrap();
    let dm = TriDexel::from_mesh(&moved, SPACING).unwrap();
    assert_eq!(dm.counts(), reference.counts());
    assert!((dm.stock().min[0] - 0.1).abs() < 1e-12 && (dm.stock().max[2] - 0.2).abs() < 1e-12);
    for g in 0..3 {
        assert!(
            (dm.volume(g) / stock.volume() - 1.0).abs() < 1e-6,
            "grid {g}"
        );
    }
}

/// The refusal of the mesh `tris` named `name`.
fn refusal(name: &str, tris: Vec<Tri>) -> MeshError {
    TriangleMesh::from_triangles(name, tris)
        .check_closed()
        .unwrap_err()
}

#[test]
fn broken_meshes_are_refused_with_located_messages() {
    let tris = in_m(&box_tris(BOX_MM.0, BOX_MM.1));
    let mm = |p: Vector3<f64>| Mm::from_m(p.into());
    // (1) one triangle missing: its three edges are open
    let mut open = tris.clone();
    let removed = open.remove(5);
    let err = refusal("open.stl", open);
    let msg = err.to_string();
    println!("open: {msg}");
    match &err {
        MeshError::Edge {
            count,
            a,
            b,
            triangles,
            fault,
            ..
        } => {
            assert_eq!(*count, 3);
            assert_eq!(*fault, EdgeFault::Open);
            assert_eq!(triangles.len(), 1);
            let corners = removed.map(mm);
            assert!(
                corners.contains(a) && corners.contains(b) && a != b,
                "{a} {b}"
            );
        }
        e => panic!("{e}"),
    }
    assert!(msg.starts_with("open.stl: ") && msg.contains("3 bad edge(s)") && msg.contains(" mm"));
    // the mesh is in m, the message in mm
    assert!(
        msg.contains("16.0000") || msg.contains("8.0000") || msg.contains("-4.0000"),
        "{msg}"
    );
    // (2) one triangle flipped: three edges used twice in the same direction, naming it
    let mut flipped = tris.clone();
    flipped[4].swap(1, 2);
    let err = refusal("flipped", flipped);
    println!("flipped: {err}");
    match &err {
        MeshError::Edge {
            count,
            triangles,
            fault,
            ..
        } => {
            assert_eq!((*count, *fault), (3, EdgeFault::SameDirection));
            assert!(triangles.contains(&4), "{triangles:?}");
        }
        e => panic!("{e}"),
    }
    // (3) all flipped: consistent but inside out, volume −16·8·4 mm³
    let inside_out: Vec<Tri> = tris.iter().map(|t| [t[0], t[2], t[1]]).collect();
    match refusal("inv", inside_out) {
        MeshError::InsideOut { volume_mm3, .. } => {
            assert!((volume_mm3 + 512.0).abs() < 1e-6, "{volume_mm3}")
        }
        e => panic!("{e}"),
    }
    // (4) two cubes sharing one edge only: that edge is used by four triangles
    let lines = [0, 1, 2].map(|_| vec![0.0, 1.0, 2.0]);
    match refusal("edge-touch", cell_surface(&lines, &[[0, 0, 0], [1, 1, 0]])) {
        MeshError::Edge {
            fault, count, a, b, ..
        } => {
            assert_eq!((fault, count), (EdgeFault::NonManifold(4), 1));
            assert_eq!((a.0[0], a.0[1], b.0[0], b.0[1]), (1e3, 1e3, 1e3, 1e3));
        }
        e => panic!("{e}"),
    }
    // (5) a degenerate triangle (collinear vertices), refused before the edges are looked at
    let mut degen = tris.clone();
    let t0 = degen[0];
    degen.push([t0[0], t0[1], t0[0] * 0.5 + t0[1] * 0.5]);
    match refusal("degen", degen) {
        MeshError::Degenerate { triangle, .. } => assert_eq!(triangle, 12),
        e => panic!("{e}"),
    }
    // (6) empty, non-finite
    assert!(matches!(
        TriangleMesh::from_triangles("empty", vec![]).check_closed(),
        Err(MeshError::Empty { .. })
    ));
    let mut nan = tris.clone();
    nan[7][2].y = f64::NAN;
    assert!(matches!(
        TriangleMesh::from_triangles("nan", nan).check_closed(),
        Err(MeshError::NonFinite {
            triangle: 7,
            vertex: 2,
            ..
        })
    ));
    // and from_mesh passes the refusal on as CutterError::Mesh
    let mut open = tris.clone();
    open.pop();
    let e = TriDexel::from_mesh(&TriangleMesh::from_triangles("o", open), SPACING).unwrap_err();
    assert!(
        matches!(&e, CutterError::Mesh(m) if matches!(**m, MeshError::Edge { .. })),
        "{e}"
    );
}

#[test]
fn bad_files_are_refused_with_located_messages() {
    let tris = box_tris(BOX_MM.0, BOX_MM.1);
    // truncated binary (its header starts with "solid": it is still recognised as binary)
    let mut bin = binary_stl(&tris);
    assert_eq!(bin.len(), 684);
    bin.truncate(674);
    let err = read("truncated", &bin, 1e-3).unwrap_err();
    let msg = err.to_string();
    println!("truncated: {msg}");
    assert!(matches!(err, MeshError::BinaryLength { .. }));
    assert!(
        msg.contains("truncated")
            && msg.contains("684")
            && msg.contains("674")
            && msg.contains("12 triangles")
    );
    assert!(msg.contains("cutter-proc-mesh-"), "names the file: {msg}");
    // a non-finite coordinate in binary names the triangle
    let mut bin = binary_stl(&tris);
    let off = 84 + 50 * 9 + 12 + 4 * 4; // triangle 9, vertex 1, y
    bin[off..off + 4].copy_from_slice(&f32::INFINITY.to_le_bytes());
    let msg = read("inf", &bin, 1e-3).unwrap_err().to_string();
    println!("inf: {msg}");
    assert!(msg.contains("triangle 9: vertex 1"), "{msg}");
    // a bad token in ASCII names its line and the token
    let text = ascii_stl(&tris);
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let idx = lines
        .iter()
        .enumerate()
        .filter(|(_, l)| l.trim_start().starts_with("vertex"))
        .nth(10)
        .unwrap()
        .0;
    lines[idx] = "      vertex 1.0 2.0.0 3.0".into();
    let err = read("badtoken", lines.join("\n").as_bytes(), 1e-3).unwrap_err();
    let msg = err.to_string();
    println!("bad token: {msg}");
    match &err {
        MeshError::Ascii { line, token, .. } => {
            assert_eq!((*line, token.as_str()), (idx + 1, "2.0.0"))
        }
        e => panic!("{e}"),
    }
    assert!(msg.contains(&format!(".stl:{}: ", idx + 1)) && msg.contains("vertex y"));
    // a misspelt keyword, a fourth vertex, a missing endsolid
    let bad_kw = text.replacen("endloop", "endlop", 2);
    let line_kw = text.lines().position(|l| l.contains("endloop")).unwrap() + 1;
    match read("kw", bad_kw.as_bytes(), 1e-3).unwrap_err() {
        MeshError::Ascii { line, token, .. } => {
            assert_eq!((line, token.as_str()), (line_kw, "endlop"))
        }
        e => panic!("{e}"),
    }
    let four = text.replacen("    endloop", "      vertex 0 0 0\n    endloop", 1);
    let msg = read("four", four.as_bytes(), 1e-3).unwrap_err().to_string();
    assert!(
        msg.contains(":7: ") && msg.contains("exactly three vertices"),
        "{msg}"
    );
    let cut = text.replace("endsolid test box\n", "");
    let msg = read("noend", cut.as_bytes(), 1e-3).unwrap_err().to_string();
    println!("no endsolid: {msg}");
    assert!(
        msg.contains("end of file") && msg.contains(&format!(":{}:", text.lines().count() - 1))
    );
    // neither format, too short, missing file, bad scale
    let msg = read("junk", b"this is not an STL file", 1e-3)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("too short"), "{msg}");
    let missing = std::env::temp_dir().join("cutter-proc-no-such-mesh.stl");
    let msg = TriangleMesh::read_stl(&missing, 1e-3, &Isometry3::identity())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("cannot read") && msg.contains("cutter-proc-no-such-mesh.stl"),
        "{msg}"
    );
    assert!(matches!(
        read("scale", text.as_bytes(), 0.0),
        Err(MeshError::Scale(_))
    ));
    // several solids in one ASCII file are one mesh
    let two = ascii_stl(&tris[..6]) + &ascii_stl(&tris[6..]);
    let m = read("two", two.as_bytes(), 1e-3).unwrap();
    assert_eq!(m.len(), 12);
    m.check_closed().unwrap();
}

/// A union of cells of a grid (mm), the solid of the volume tests.
struct CellSolid {
    lines: [Vec<f64>; 3],
    cells: Vec<[usize; 3]>,
}

impl CellSolid {
    fn tris(&self) -> Vec<Tri> {
        cell_surface(&self.lines, &self.cells)
    }
    fn extent(&self, c: &[usize; 3], a: usize) -> [f64; 2] {
        [self.lines[a][c[a]], self.lines[a][c[a] + 1]]
    }
    fn volume(&self) -> f64 {
        self.cells
            .iter()
            .map(|c| {
                (0..3)
                    .map(|a| self.extent(c, a)[1] - self.extent(c, a)[0])
                    .product::<f64>()
            })
            .sum()
    }
    /// Material length (mm) of the line along axis `g` through `p` (mm; its coordinate g is ignored). On a cell
    /// face (within 1e-9 mm) either side is accepted: the lengths at p ± 1e-6 mm on the transverse axes.
    fn lengths_along(&self, g: usize, p: [f64; 3]) -> Vec<f64> {
        let t = [(g + 1) % 3, (g + 2) % 3];
        let mut out = Vec::new();
        for d0 in [-1e-6, 1e-6] {
            for d1 in [-1e-6, 1e-6] {
                let mut q = p;
                q[t[0]] += d0;
                q[t[1]] += d1;
                let len: f64 = self
                    .cells
                    .iter()
                    .filter(|c| {
                        t.iter().all(|&a| {
                            let [lo, hi] = self.extent(c, a);
                            lo < q[a] && q[a] < hi
                        })
                    })
                    .map(|c| self.extent(c, g)[1] - self.extent(c, g)[0])
                    .sum();
                out.push(len);
            }
        }
        let on_face = t
            .iter()
            .any(|&a| self.lines[a].iter().any(|l| (l - p[a]).abs() < 1e-9));
        if !on_face {
            out.truncate(1);
        }
        out
    }
}

/// L-shaped block (mm): [0, lx] × ([0, 8] × [−4, 0] ∪ [0, 12.1] × [−6.1, −4]).
fn l_block_mm(lx: f64) -> CellSolid {
    CellSolid {
        lines: [vec![0.0, lx], vec![0.0, 8.0, 12.1], vec![-6.1, -4.0, 0.0]],
        cells: vec![[0, 0, 0], [0, 1, 0], [0, 0, 1]],
    }
}

/// Box 20 × 16 × 5 mm with a 6.3 × 4.7 mm through-hole along z (its wall y = 5.3 mm is in the plane of a row
/// of z rays).
fn holed_box_mm() -> CellSolid {
    CellSolid {
        lines: [
            vec![0.0, 6.85, 13.15, 20.0],
            vec![0.0, 5.3, 10.0, 16.0],
            vec![0.0, 5.0],
        ],
        cells: (0..3)
            .flat_map(|i| (0..3).map(move |j| [i, j, 0]))
            .filter(|c| *c != [1, 1, 0])
            .collect(),
    }
}

#[test]
fn l_block_and_holed_box_have_their_analytic_volume() {
    let rot = Isometry3::from_parts(
        Translation3::new(0.3, 0.1, -0.02),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 0.5 * PI),
    );
    let tilt = Isometry3::from_parts(
        Translation3::new(-0.01, 0.02, 0.0),
        UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5),
    );
    let cases = [
        ("L block", l_block_mm(10.0), Isometry3::identity()),
        ("holed box", holed_box_mm(), Isometry3::identity()),
        ("L block, rotated 90° about z", l_block_mm(10.0), rot),
        ("holed box, rotated 90° about z", holed_box_mm(), rot),
        ("holed box, tilted", holed_box_mm(), tilt),
    ];
    assert!((holed_box_mm().volume() - (20.0 * 16.0 - 6.3 * 4.7) * 5.0).abs() < 1e-9);
    assert!((l_block_mm(10.0).volume() - 10.0 * (8.0 * 4.0 + 12.1 * 2.1)).abs() < 1e-9);
    for (label, solid, placement) in cases {
        let f = TempFile::new("volume", &binary_stl(&solid.tris()));
        let mesh = TriangleMesh::read_stl(&f.0, 1e-3, &placement).unwrap();
        let v_mm3 = solid.volume();
        let v = v_mm3 * 1e-9;
        assert!((mesh.signed_volume() / v - 1.0).abs() < 1e-6, "{label}");
        let d = TriDexel::from_mesh(&mesh, SPACING).unwrap();
        let errs = [0, 1, 2].map(|g| d.volume(g) / v - 1.0);
        println!(
            "{label}: counts {:?}, volume error per grid {:.4?} % (analytic {v_mm3:.3} mm³)",
            d.counts(),
            errs.map(|e| 100.0 * e)
        );
        for (g, e) in errs.iter().enumerate() {
            assert!(e.abs() < 0.01, "{label}: grid {g}: {e}");
        }
        if placement != Isometry3::identity() {
            continue;
        }
        // unmoved: every ray has the material length of the line through its cell centre (f32 rounding)
        let mut on_face = 0;
        for g in 0..3 {
            let grid = d.grid(g);
            let t = grid.transverse;
            for i1 in 0..grid.counts[1] {
                for i0 in 0..grid.counts[0] {
                    let mut p = [0.0; 3];
                    p[t[0]] = d.cell_centre(t[0], i0) * 1e3;
                    p[t[1]] = d.cell_centre(t[1], i1) * 1e3;
                    let expected = solid.lengths_along(g, p);
                    on_face += usize::from(expected.len() > 1);
                    let got = grid.ray(i0, i1).length() * 1e3;
                    assert!(
                        expected.iter().any(|e| (got - e).abs() < 2e-6),
                        "{label}: grid {g} ray ({i0}, {i1}) at {p:?} mm: {got} mm, expected {expected:?}"
                    );
                }
            }
        }
        println!("{label}: every ray exact ({on_face} rays in the plane of a face)");
        if label == "holed box" {
            assert!(on_face > 0, "the wall y = 5.3 mm meets a row of rays");
        }
    }
}

/// Polyhedral sphere (icosahedron subdivided `levels` times), radius `r`, centre `c` (m).
fn icosphere(r: f64, c: Vector3<f64>, levels: usize) -> Vec<Tri> {
    // the 12 vertices (0, ±1, ±φ) and their cyclic permutations; the 20 faces are the triples at mutual
    // distance 2, oriented outward
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v = Vec::new();
    for a in 0..3 {
        for (s1, s2) in [(-1.0, -phi), (-1.0, phi), (1.0, -phi), (1.0, phi)] {
            let mut x = [0.0; 3];
            (x[(a + 1) % 3], x[(a + 2) % 3]) = (s1, s2);
            v.push(Vector3::from(x));
        }
    }
    let mut tris: Vec<Tri> = Vec::new();
    for i in 0..12 {
        for j in i + 1..12 {
            for k in j + 1..12 {
                let t = [v[i], v[j], v[k]];
                if (0..3).all(|e| ((t[e] - t[(e + 1) % 3]).norm() - 2.0).abs() < 1e-9) {
                    let out = t[0].dot(&(t[1] - t[0]).cross(&(t[2] - t[0]))) > 0.0;
                    tris.push(if out { t } else { [t[0], t[2], t[1]] }.map(|x| x.normalize()));
                }
            }
        }
    }
    assert_eq!(tris.len(), 20);
    for _ in 0..levels {
        // (x + y) is commutative in IEEE arithmetic: both triangles of an edge get the same midpoint
        let mid = |x: Vector3<f64>, y: Vector3<f64>| (x + y).normalize();
        tris = tris
            .iter()
            .flat_map(|&[a, b, c]| {
                let (ab, bc, ca) = (mid(a, b), mid(b, c), mid(c, a));
                [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
            })
            .collect();
    }
    tris.iter().map(|t| t.map(|x| c + r * x)).collect()
}

#[test]
fn sphere_mesh_has_its_polyhedral_volume() {
    // generic triangles (no face normal to a ray): 1280 triangles, radius 6 mm
    let tris = icosphere(6e-3, Vector3::new(0.011, -0.003, 0.0021), 3);
    let v: f64 = tris.iter().map(|[a, b, c]| a.dot(&b.cross(c))).sum::<f64>() / 6.0;
    let sphere = 4.0 / 3.0 * PI * 6e-3f64.powi(3);
    assert!(v < sphere && v > 0.97 * sphere, "{v} vs {sphere}");
    let mesh = TriangleMesh::from_triangles("sphere", tris);
    mesh.check_closed().unwrap();
    let d = TriDexel::from_mesh(&mesh, SPACING).unwrap();
    let errs = [0, 1, 2].map(|g| 100.0 * (d.volume(g) / v - 1.0));
    println!(
        "sphere: counts {:?}, volume error per grid {errs:.4?} %",
        d.counts()
    );
    for e in errs {
        assert!(e.abs() < 0.5, "{errs:?}");
    }
    // every ray is one interval (convex)
    for g in 0..3 {
        assert!(d.grid(g).rays().iter().all(|r| r.as_slice().len() <= 1));
    }
}

#[test]
fn reset_restores_the_mesh_stock() {
    let mesh = TriangleMesh::from_triangles("L", in_m(&l_block_mm(12.0).tris()));
    let case = paper_case();
    let mut e = DexelEngine::from_mesh(
        case.tool.clone(),
        case.coefficients,
        case.parameters,
        &mesh,
        DexelParameters::default(),
    )
    .unwrap();
    let v0 = [0, 1, 2].map(|g| e.workpiece().volume(g));
    let mut removed = 0.0;
    e.reset(1e-4);
    let v = Vector3::new(0.0375, 0.0, 0.0);
    for n in 0..800 {
        let t = n as f64 * 1e-4;
        let r = e
            .step(&state(
                t,
                Vector3::new(-0.0052 + v.x * t, 0.0, -0.002),
                down(),
                v,
            ))
            .unwrap();
        removed += r.removed_volume;
    }
    assert!(removed > 1e-9, "the pass cut: {removed}");
    let cut = [0, 1, 2].map(|g| e.workpiece().volume(g));
    println!(
        "reset: volume {:.4e} m³, {:.4e} after the cut ({removed:.4e} removed)",
        v0[2], cut[2]
    );
    assert!(cut[2] < v0[2] - 1e-9);
    e.reset(1e-4);
    let back = [0, 1, 2].map(|g| e.workpiece().volume(g));
    assert_eq!(back, v0);
    // reset is to the mesh stock, not to its bounding box
    let bbox = e.workpiece().stock().volume();
    assert!(back[2] < 0.9 * bbox, "{back:?} vs box {bbox}");
}

/// Mean force over 3 revolutions of a straight half-immersion up-milling pass (paper's case, ap = 2 mm, the
/// tool centre on y = 0) through `engine`'s stock, with the centre from x = 5.5 mm; also the volume removed
/// from the z grid (exact along the tool axis, whatever the cell layout in z).
fn mean_force(engine: &mut DexelEngine) -> (Vector3<f64>, f64, usize) {
    let case = paper_case();
    let dt = 1e-4;
    engine.reset(dt);
    let v0 = engine.workpiece().volume(2);
    let period = 2.0 * PI / case.parameters.spindle_speed;
    let vf = 2.0 * 1e-4 / period;
    let v = Vector3::new(vf, 0.0, 0.0);
    let x0 = -0.0052;
    let t_win = (0.0055 - x0) / vf;
    let win = 3.0 * period;
    let mut mean = Vector3::zeros();
    let mut n_win = 0usize;
    let mut n = 0;
    loop {
        let t = n as f64 * dt;
        if t >= t_win + win {
            break;
        }
        let r = engine
            .step(&state(t, Vector3::new(x0 + vf * t, 0.0, -2e-3), down(), v))
            .unwrap();
        if t >= t_win {
            mean += r.force;
            n_win += 1;
        }
        n += 1;
    }
    assert_eq!(engine.deep_material_hits(), 0);
    (
        mean / n_win as f64,
        v0 - engine.workpiece().volume(2),
        n_win,
    )
}

#[test]
fn pass_through_a_mesh_stock_gives_the_box_stock_force() {
    let case = paper_case();
    let lx = 12.0; // mm: the window ends 5.9 mm before the far face
    let stock = StockBox::new([0.0, 0.0, -0.004], [lx * 1e-3, 0.008, 0.0]).unwrap();
    let make = |mesh: Option<&TriangleMesh>| {
        let (t, k, p, d) = (
            case.tool.clone(),
            case.coefficients,
            case.parameters,
            DexelParameters::default(),
        );
        match mesh {
            Some(m) => DexelEngine::from_mesh(t, k, p, m, d).unwrap(),
            None => DexelEngine::new(t, k, p, stock, d).unwrap(),
        }
    };
    let mut boxed = make(None);
    let (f_box, rem_box, n_win) = mean_force(&mut boxed);
    assert_eq!(n_win, 160);
    // the L block: the box plus material below z = −4 mm reaching y = 12.1 mm, far from the tool; its
    // bounding box gives another cell layout in y and z
    let f = TempFile::new("l-pass", ascii_stl(&l_block_mm(lx).tris()).as_bytes());
    let mesh = TriangleMesh::read_stl(&f.0, 1e-3, &Isometry3::identity()).unwrap();
    let mut l = make(Some(&mesh));
    let s_l = l.workpiece().spacing();
    assert!((s_l[1] - SPACING).abs() > 1e-6 * SPACING || (s_l[2] - SPACING).abs() > 1e-6 * SPACING);
    let (f_l, rem_l, _) = mean_force(&mut l);
    // the box as 12 triangles: the same rays as the StockBox, hence the same forces
    let bt = box_tris(stock.min, stock.max);
    let mut bm = make(Some(&TriangleMesh::from_triangles("box", bt)));
    let (f_bm, rem_bm, _) = mean_force(&mut bm);
    let (cf, _) = closed_form_mean(
        &case.coefficients,
        0.0,
        PI / 2.0,
        2e-3,
        2e-4,
        2,
        case.tool.radius(),
        case.tool.helix_angle,
    );
    println!(
        "mean F: box stock {:.3?}, L mesh {:.3?} (spacing {:.4?} mm), box mesh {:.3?}; closed form {:.3?} N; \
         removed from the z grid {rem_box:.4e} / {rem_l:.4e} / {rem_bm:.4e} m³",
        f_box.as_slice(),
        f_l.as_slice(),
        s_l.map(|s| s * 1e3),
        f_bm.as_slice(),
        cf.as_slice()
    );
    assert_eq!(f_bm, f_box, "box mesh = StockBox");
    assert_eq!(rem_bm, rem_box);
    let fref = f_box.norm();
    for i in 0..3 {
        let err = (f_l[i] - f_box[i]).abs() / fref;
        println!("component {i}: L mesh vs box {:.3} % of |F̄|", 100.0 * err);
        assert!(err <= 0.01, "component {i}: {f_l:?} vs {f_box:?}");
    }
    assert!((f_l.norm() / fref - 1.0).abs() <= 0.01);
    assert!(
        (rem_l / rem_box - 1.0).abs() <= 0.01,
        "{rem_l} vs {rem_box}"
    );
    // and both are the physics: within 2 % of the closed form (as dexel_straight_cut.rs)
    assert!((f_box - cf).norm() <= 0.02 * cf.norm() && (f_l - cf).norm() <= 0.02 * cf.norm());
}
