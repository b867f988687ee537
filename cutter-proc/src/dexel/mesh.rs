//! Workpiece stock given as a closed triangle mesh (STL), converted to the tri-dexel model by ray casting.
//!
//! # Units and placement
//! The mesh is held in m, world frame: a file's coordinates are multiplied by `scale` (m per file unit, 1e-3 for
//! a file in mm) and then moved by the rigid `placement` (p_world = placement · (scale · p_file)). Error messages
//! print points in mm and count triangles from 0, ASCII lines from 1.
//!
//! # Reading
//! [`TriangleMesh::read_stl`] reads binary and ASCII STL. A binary file is an 80-byte header, a little-endian u32
//! triangle count n and 50 bytes per triangle (normal, three vertices as 3 × f32, a u16 attribute); since a
//! binary header may itself begin with `solid`, the length is checked first: a file of exactly 84 + 50·n bytes
//! is binary, otherwise it is read as ASCII (`solid … facet normal … outer loop vertex x y z ×3 endloop endfacet
//! … endsolid`, keywords in any case, several solids one after the other) when it starts with `solid` and is
//! text, else it is refused as a binary file of the wrong length. The stored normals are ignored: the
//! orientation is the vertex order (counter-clockwise seen from outside, right-hand rule).
//!
//! # Closedness ([`TriangleMesh::check_closed`])
//! Vertices are merged when they lie within q = [`MERGE_TOLERANCE`]·L of each other on every axis (L the largest
//! extent of the mesh's bounding box): each vertex is snapped to the lattice of pitch q around the bounding box's
//! lower corner and merged, in file order, with the first earlier vertex within q found in its own or the 26
//! neighbouring lattice cells (a hash map on the integer lattice coordinates: deterministic). Then, in this order:
//! no triangles, a non-finite coordinate, a degenerate triangle (two vertices merged, or its height over its
//! longest edge ≤ q), and every undirected edge must be used by exactly two triangles in opposite directions
//! (closed, manifold, consistently oriented: the error names the first bad edge by triangle index, its end
//! points and the number of bad edges), and the divergence-theorem volume V = Σ a·(b × c)/6 must be > 0 (an
//! inside-out mesh, all triangles facing inward, has V < 0).
//!
//! # Ray casting ([`TriDexel::from_mesh`])
//! The grids are those of [`TriDexel::new`] for the mesh's bounding box (so a box-shaped mesh gives exactly the
//! rays, cells and intervals of the box). Each ray of grid g is the line parallel to axis g through its cell
//! centre. Because the rays are axis-aligned, the watertight ray/triangle test of Woop, Benthin & Wald (2013,
//! "Watertight Ray/Triangle Intersection", JCGT 2(1)) needs no shear: the triangle is projected on the
//! transverse plane and the ray's point is inside when the three 2-D edge functions e = (B − X) × (C − X) have
//! the sign of the projected area (triangles seen edge-on, projected area 0, are not crossed). The test is made
//! exact: the merged vertices and the ray points are taken on the integer lattice of pitch q and the edge
//! functions are evaluated in i128 arithmetic, so the two triangles of an edge always decide it the same way.
//! A ray through an edge or a vertex is decided by the tie-break of simulation of simplicity (Edelsbrunner &
//! Mücke 1990, ACM ToG 9(1)): the ray's point is perturbed symbolically to X + (ε, ε²) along the two transverse
//! axes (increasing order), i.e. when e = 0 its sign is that of (B₂ − C₂), else of (C₁ − B₁). The perturbed
//! point lies on no edge, so a ray through a shared edge or vertex crosses the surface exactly once there (or,
//! at a silhouette, twice at the same parameter: an empty interval). The crossing parameter is computed from
//! the plane of the triangle in f64 (exact for a face normal to the ray), clamped to the triangle's range along
//! the ray and to the box.
//!
//! Each triangle is scattered to the rays inside its projected bounding box (a binary search of the sorted ray
//! coordinates per transverse axis: the per-grid 2-D bucketing; the cost is the number of (triangle, ray) pairs
//! whose boxes overlap, not rays × triangles). The crossings of each ray are sorted by (parameter, entering
//! first) and turned into material intervals by the winding number: entering (outward normal against the ray,
//! +1) and leaving (−1) crossings are summed and the ray is in material where the sum is > 0. For a closed,
//! consistently oriented, non-self-intersecting mesh this is the parity (even–odd) rule of the Jordan–Brouwer
//! theorem; the sum returns to 0 at the end of every ray because the inside decisions are exact. Touching
//! intervals are merged; the result is stored as the workpiece's initial stock, which
//! [`TriDexel::reset`] restores.
//!
//! References for the classical floating-point test: Möller & Trumbore (1997), "Fast, minimum storage
//! ray/triangle intersection", J. Graphics Tools 2(1).

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Point3, Vector3};

use crate::error::{CutterError, EdgeFault, MeshError, Mm};
use crate::stock::StockBox;

use super::grid::TriDexel;
use super::intervals::IntervalList;

/// Vertex merge tolerance, relative to the largest extent of the mesh's bounding box.
pub const MERGE_TOLERANCE: f64 = 1e-9;

/// A triangle mesh in m, world frame; vertices counter-clockwise seen from outside.
#[derive(Debug, Clone)]
pub struct TriangleMesh {
    name: String,
    triangles: Vec<[Vector3<f64>; 3]>,
}

/// The mesh after vertex merging and the closedness checks.
struct Welded {
    /// Merged vertex positions (m): the first vertex of each merged group.
    verts: Vec<Vector3<f64>>,
    /// Their integer lattice coordinates (pitch `q` from `origin`).
    keys: Vec<[i64; 3]>,
    /// Triangles as merged vertex indices.
    tris: Vec<[u32; 3]>,
    origin: [f64; 3],
    q: f64,
    min: [f64; 3],
    max: [f64; 3],
}

impl TriangleMesh {
    /// A mesh from triangles (m, world); `name` stands for the source in error messages.
    pub fn from_triangles(name: impl Into<String>, triangles: Vec<[Vector3<f64>; 3]>) -> Self {
        Self {
            name: name.into(),
            triangles,
        }
    }

    /// Read a binary or ASCII STL file; coordinates × `scale` (m per file unit, 1e-3 for mm), then moved by
    /// `placement`. Only the format is checked here; see [`TriangleMesh::check_closed`].
    pub fn read_stl(
        path: &Path,
        scale: f64,
        placement: &Isometry3<f64>,
    ) -> Result<Self, MeshError> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| MeshError::Io {
            path: name.clone(),
            source,
        })?;
        Self::parse_stl(&name, &bytes, scale, placement)
    }

    /// [`TriangleMesh::read_stl`] of the file's contents `bytes`; `name` stands for the file in error messages.
    pub fn parse_stl(
        name: &str,
        bytes: &[u8],
        scale: f64,
        placement: &Isometry3<f64>,
    ) -> Result<Self, MeshError> {
        if !(scale.is_finite() && scale > 0.0) {
            return Err(MeshError::Scale(scale));
        }
        let map = |p: [f64; 3]| (placement * Point3::from(Vector3::from(p) * scale)).coords;
        let triangles = match binary_count(name, bytes)? {
            Some(n) => read_binary(name, bytes, n, map)?,
            None => read_ascii(name, bytes, map)?,
        };
        Ok(Self::from_triangles(name, triangles))
    }

    /// The name of the source (the file's path).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The triangles (m, world).
    pub fn triangles(&self) -> &[[Vector3<f64>; 3]] {
        &self.triangles
    }
    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }
    /// Whether there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Lowest and highest corner of the bounding box (m), `None` for an empty mesh.
    pub fn bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        let mut it = self.triangles.iter().flatten();
        let first = it.next()?;
        let (mut lo, mut hi) = (*first, *first);
        for p in it {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        Some((lo.into(), hi.into()))
    }

    /// Divergence-theorem volume Σ a·(b × c)/6 (m³, about the bounding box's centre): > 0 for an outward
    /// oriented closed mesh. No merging or checks.
    pub fn signed_volume(&self) -> f64 {
        let Some((lo, hi)) = self.bounds() else {
            return 0.0;
        };
        let c = (Vector3::from(lo) + Vector3::from(hi)) * 0.5;
        signed_volume(self.triangles.iter().map(|t| t.map(|p| p - c)))
    }

    /// Check that the mesh bounds a solid: not empty, finite, no degenerate triangle, every edge used by exactly
    /// two triangles in opposite directions (after merging vertices within [`MERGE_TOLERANCE`]·L), positive
    /// volume. See the module documentation.
    pub fn check_closed(&self) -> Result<(), MeshError> {
        self.weld().map(|_| ())
    }

    /// Merge the vertices and check closedness.
    fn weld(&self) -> Result<Welded, MeshError> {
        let name = || self.name.clone();
        if self.triangles.is_empty() {
            return Err(MeshError::Empty { name: name() });
        }
        for (i, t) in self.triangles.iter().enumerate() {
            for (v, p) in t.iter().enumerate() {
                if let Some(&value) = p.iter().find(|c| !c.is_finite()) {
                    return Err(MeshError::NonFinite {
                        name: name(),
                        triangle: i,
                        vertex: v,
                        value,
                    });
                }
            }
        }
        let (lo, hi) = self.bounds().unwrap_or_default();
        let size = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max);
        let degenerate = |i: usize| MeshError::Degenerate {
            name: name(),
            triangle: i,
            vertices: self.triangles[i].map(|p| Mm::from_m(p.into())),
        };
        if !size.is_finite() || size <= 0.0 {
            return Err(degenerate(0));
        }
        let q = MERGE_TOLERANCE * size;
        let key_of = |p: &Vector3<f64>| -> [i64; 3] {
            [0, 1, 2].map(|a| ((p[a] - lo[a]) / q).round() as i64)
        };
        let mut cells: HashMap<[i64; 3], u32> = HashMap::new();
        let mut verts: Vec<Vector3<f64>> = Vec::new();
        let mut keys: Vec<[i64; 3]> = Vec::new();
        let mut tris = Vec::with_capacity(self.triangles.len());
        for t in &self.triangles {
            let ids = t.map(|p| {
                let k = key_of(&p);
                let mut best: Option<u32> = None;
                for dz in -1..=1 {
                    for dy in -1..=1 {
                        for dx in -1..=1 {
                            let Some(&id) = cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) else {
                                continue;
                            };
                            let d = (verts[id as usize] - p).abs().max();
                            if d <= q && best.is_none_or(|b| id < b) {
                                best = Some(id);
                            }
                        }
                    }
                }
                best.unwrap_or_else(|| {
                    let id = verts.len() as u32;
                    verts.push(p);
                    keys.push(k);
                    cells.insert(k, id);
                    id
                })
            });
            tris.push(ids);
        }
        for (i, t) in tris.iter().enumerate() {
            if t[0] == t[1] || t[1] == t[2] || t[2] == t[0] {
                return Err(degenerate(i));
            }
            let [a, b, c] = t.map(|v| verts[v as usize]);
            let l2 = [(b - a), (c - b), (a - c)]
                .iter()
                .map(|e| e.norm_squared())
                .fold(0.0, f64::max);
            if (b - a).cross(&(c - a)).norm() <= q * l2.sqrt() {
                return Err(degenerate(i));
            }
        }
        check_edges(&self.name, &verts, &tris)?;
        let centre = (Vector3::from(lo) + Vector3::from(hi)) * 0.5;
        let volume = signed_volume(tris.iter().map(|t| t.map(|v| verts[v as usize] - centre)));
        if volume.is_nan() || volume <= 0.0 {
            return Err(MeshError::InsideOut {
                name: name(),
                volume_mm3: volume * 1e9,
            });
        }
        let (mut min, mut max) = (verts[0], verts[0]);
        for p in &verts {
            min = min.inf(p);
            max = max.sup(p);
        }
        Ok(Welded {
            verts,
            keys,
            tris,
            origin: lo,
            q,
            min: min.into(),
            max: max.into(),
        })
    }
}

fn signed_volume(tris: impl Iterator<Item = [Vector3<f64>; 3]>) -> f64 {
    tris.map(|[a, b, c]| a.dot(&b.cross(&c))).sum::<f64>() / 6.0
}

/// Every undirected edge used by exactly two triangles, in opposite directions.
fn check_edges(name: &str, verts: &[Vector3<f64>], tris: &[[u32; 3]]) -> Result<(), MeshError> {
    // (low vertex, high vertex, triangle, from, to)
    let mut edges: Vec<(u32, u32, u32, u32, u32)> = Vec::with_capacity(3 * tris.len());
    for (i, t) in tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            edges.push((a.min(b), a.max(b), i as u32, a, b));
        }
    }
    edges.sort_unstable();
    let mut count = 0usize;
    let mut first: Option<(u32, EdgeFault, u32, u32, Vec<usize>)> = None;
    for group in edges.chunk_by(|x, y| (x.0, x.1) == (y.0, y.1)) {
        let fault = match group {
            [_] => EdgeFault::Open,
            [x, y] if x.3 == y.3 => EdgeFault::SameDirection,
            [_, _] => continue,
            _ => EdgeFault::NonManifold(group.len()),
        };
        count += 1;
        // the group is sorted by triangle index
        let lead = group[0].2;
        if first.as_ref().is_none_or(|f| lead < f.0) {
            let tris = group.iter().map(|e| e.2 as usize).collect();
            first = Some((lead, fault, group[0].3, group[0].4, tris));
        }
    }
    match first {
        None => Ok(()),
        Some((_, fault, a, b, triangles)) => Err(MeshError::Edge {
            name: name.to_owned(),
            count,
            a: Mm::from_m(verts[a as usize].into()),
            b: Mm::from_m(verts[b as usize].into()),
            triangles,
            fault,
        }),
    }
}

/// The triangle count of a binary STL (`None`: ASCII), or why the bytes are neither.
fn binary_count(name: &str, bytes: &[u8]) -> Result<Option<usize>, MeshError> {
    let len = bytes.len() as u64;
    let count = (len >= 84).then(|| {
        u64::from(u32::from_le_bytes([
            bytes[80], bytes[81], bytes[82], bytes[83],
        ]))
    });
    if let Some(n) = count {
        if 84 + 50 * n == len {
            return Ok(Some(n as usize));
        }
    }
    let text = bytes.trim_ascii_start();
    let solid = text.len() >= 5 && text[..5].eq_ignore_ascii_case(b"solid");
    if solid && !bytes.contains(&0) && std::str::from_utf8(bytes).is_ok() {
        return Ok(None);
    }
    let reason = match count {
        None => format!(
            "{len} bytes: too short for a binary STL (80-byte header and a 4-byte triangle count) and not an \
             ASCII STL (which starts with `solid`)"
        ),
        Some(n) => format!(
            "binary STL of {n} triangles (the count in bytes 80–83) must be 84 + 50·{n} = {} bytes, but the file \
             has {len} bytes: truncated or not an STL file{}",
            84 + 50 * n,
            if solid {
                " (it starts with `solid` but is not ASCII text)"
            } else {
                ""
            }
        ),
    };
    Err(MeshError::BinaryLength {
        name: name.to_owned(),
        reason,
    })
}

fn read_binary(
    name: &str,
    bytes: &[u8],
    n: usize,
    map: impl Fn([f64; 3]) -> Vector3<f64>,
) -> Result<Vec<[Vector3<f64>; 3]>, MeshError> {
    let mut out = Vec::with_capacity(n);
    for (i, rec) in bytes[84..].chunks_exact(50).enumerate() {
        let f = |k: usize| {
            let o = 12 + 4 * k;
            f64::from(f32::from_le_bytes([
                rec[o],
                rec[o + 1],
                rec[o + 2],
                rec[o + 3],
            ]))
        };
        let mut tri = [Vector3::zeros(); 3];
        for (v, p) in tri.iter_mut().enumerate() {
            let c = [f(3 * v), f(3 * v + 1), f(3 * v + 2)];
            if let Some(&value) = c.iter().find(|x| !x.is_finite()) {
                return Err(MeshError::NonFinite {
                    name: name.to_owned(),
                    triangle: i,
                    vertex: v,
                    value,
                });
            }
            *p = map(c);
        }
        out.push(tri);
    }
    Ok(out)
}

/// Whitespace-separated tokens of an ASCII STL with their line numbers (from 1).
struct Tokens<'a> {
    name: &'a str,
    toks: Vec<(usize, &'a str)>,
    pos: usize,
    last_line: usize,
}

impl<'a> Tokens<'a> {
    fn new(name: &'a str, text: &'a str) -> Self {
        let mut toks = Vec::new();
        let mut last_line = 1;
        for (i, line) in text.lines().enumerate() {
            last_line = i + 1;
            toks.extend(line.split_whitespace().map(|t| (i + 1, t)));
        }
        Self {
            name,
            toks,
            pos: 0,
            last_line,
        }
    }
    fn next(&mut self) -> Option<(usize, &'a str)> {
        let t = self.toks.get(self.pos).copied();
        self.pos += 1;
        t
    }
    fn error(&self, at: Option<(usize, &str)>, expected: String) -> MeshError {
        let (line, token) = at.unwrap_or((self.last_line, "end of file"));
        MeshError::Ascii {
            name: self.name.to_owned(),
            line,
            token: token.to_owned(),
            expected,
        }
    }
    /// Skip the rest of line `line` (a solid's name).
    fn skip_line(&mut self, line: usize) {
        while self.toks.get(self.pos).is_some_and(|t| t.0 == line) {
            self.pos += 1;
        }
    }
    fn keyword(&mut self, kw: &str, hint: &str) -> Result<usize, MeshError> {
        match self.next() {
            Some((l, t)) if t.eq_ignore_ascii_case(kw) => Ok(l),
            at => Err(self.error(at, format!("expected `{kw}`{hint}"))),
        }
    }
    fn number(&mut self, what: &str) -> Result<f64, MeshError> {
        let at = self.next();
        match at.map(|(_, t)| t.parse::<f64>()) {
            Some(Ok(x)) if x.is_finite() => Ok(x),
            Some(Ok(_)) => Err(self.error(at, format!("expected a finite number ({what})"))),
            _ => Err(self.error(at, format!("expected a number ({what})"))),
        }
    }
}

fn read_ascii(
    name: &str,
    bytes: &[u8],
    map: impl Fn([f64; 3]) -> Vector3<f64>,
) -> Result<Vec<[Vector3<f64>; 3]>, MeshError> {
    let text = std::str::from_utf8(bytes).unwrap_or_default();
    let mut t = Tokens::new(name, text);
    let line = t.keyword("solid", " (ASCII STL)")?;
    t.skip_line(line);
    let mut out = Vec::new();
    loop {
        match t.next() {
            Some((_, w)) if w.eq_ignore_ascii_case("facet") => {
                t.keyword("normal", " after `facet`")?;
                for c in ["normal x", "normal y", "normal z"] {
                    t.number(c)?;
                }
                t.keyword("outer", "")?;
                t.keyword("loop", " after `outer`")?;
                let mut tri = [Vector3::zeros(); 3];
                for p in &mut tri {
                    t.keyword("vertex", " (a facet has three vertices)")?;
                    let mut c = [0.0; 3];
                    for (x, w) in c.iter_mut().zip(["vertex x", "vertex y", "vertex z"]) {
                        *x = t.number(w)?;
                    }
                    *p = map(c);
                }
                t.keyword("endloop", " (a facet has exactly three vertices)")?;
                t.keyword("endfacet", "")?;
                out.push(tri);
            }
            Some((l, w)) if w.eq_ignore_ascii_case("endsolid") => {
                t.skip_line(l);
                match t.next() {
                    None => return Ok(out),
                    Some((l, w)) if w.eq_ignore_ascii_case("solid") => t.skip_line(l),
                    at => return Err(t.error(at, "expected `solid` or the end of the file".into())),
                }
            }
            at => return Err(t.error(at, "expected `facet` or `endsolid`".into())),
        }
    }
}

/// Exact sign of the 2-D edge function (B − X) × (C − X) at X perturbed to X + (ε, ε²) (simulation of
/// simplicity): never 0 unless B = C.
#[inline]
fn edge_sign(b: [i128; 2], c: [i128; 2], x: [i128; 2]) -> i128 {
    let e = (b[0] - x[0]) * (c[1] - x[1]) - (b[1] - x[1]) * (c[0] - x[0]);
    if e != 0 {
        e.signum()
    } else if b[1] != c[1] {
        (b[1] - c[1]).signum()
    } else {
        (c[0] - b[0]).signum()
    }
}

/// Material intervals of one ray from its crossings (ray, parameter from the box's lower face, +1 entering /
/// −1 leaving), sorted by parameter with entering first at equal parameters.
fn intervals(crossings: &[(u32, f64, i8)]) -> IntervalList {
    let mut iv: Vec<[f32; 2]> = Vec::new();
    let mut w = 0i32;
    let mut start = 0.0;
    for &(_, t, s) in crossings {
        let next = w + i32::from(s);
        if w <= 0 && next > 0 {
            start = t;
        } else if w > 0 && next <= 0 {
            let (a, b) = (start as f32, t as f32);
            match iv.last_mut() {
                Some(last) if a <= last[1] => last[1] = last[1].max(b),
                _ if b > a => iv.push([a, b]),
                _ => {}
            }
        }
        w = next;
    }
    debug_assert_eq!(w, 0, "winding number at the end of a ray");
    let (Some(first), Some(last)) = (iv.first(), iv.last()) else {
        return IntervalList::single(0.0, 0.0);
    };
    let mut list = IntervalList::single(first[0], last[1]);
    for pair in iv.windows(2) {
        list.subtract(pair[0][1], pair[1][0]);
    }
    list
}

/// The rays of grid `g` of `d` cast against the welded mesh.
fn cast_grid(d: &TriDexel, w: &Welded, g: usize) -> Vec<IntervalList> {
    let grid = d.grid(g);
    let [a0, a1] = grid.transverse;
    let counts = grid.counts;
    let min_g = d.stock().min[g];
    let ext_g = d.stock().max[g] - min_g;
    // cell centres (m) and their lattice coordinates, per transverse axis (increasing)
    let centre = |a: usize, n: usize| (0..n).map(|i| d.cell_centre(a, i)).collect::<Vec<_>>();
    let real = [centre(a0, counts[0]), centre(a1, counts[1])];
    let lat: [Vec<i128>; 2] = [(a0, &real[0]), (a1, &real[1])].map(|(a, r)| {
        r.iter()
            .map(|c| i128::from(((c - w.origin[a]) / w.q).round() as i64))
            .collect()
    });
    let flip = if g == 1 { -1 } else { 1 };
    let mut hits: Vec<(u32, f64, i8)> = Vec::new();
    for tri in &w.tris {
        let k = tri.map(|v| {
            let key = w.keys[v as usize];
            [i128::from(key[a0]), i128::from(key[a1])]
        });
        let det =
            (k[1][0] - k[0][0]) * (k[2][1] - k[0][1]) - (k[1][1] - k[0][1]) * (k[2][0] - k[0][0]);
        if det == 0 {
            continue; // seen edge-on: not crossed
        }
        let inside = det.signum();
        // entering when the outward normal's g component is < 0
        let sign: i8 = if det.signum() * flip < 0 { 1 } else { -1 };
        let range = |j: usize| {
            let lo = k.iter().map(|p| p[j]).min().unwrap_or(0);
            let hi = k.iter().map(|p| p[j]).max().unwrap_or(0);
            lat[j].partition_point(|&x| x < lo)..lat[j].partition_point(|&x| x <= hi)
        };
        let (r0, r1) = (range(0), range(1));
        if r0.is_empty() || r1.is_empty() {
            continue;
        }
        let p = tri.map(|v| w.verts[v as usize]);
        let n = (p[1] - p[0]).cross(&(p[2] - p[0]));
        let g_lo = p.iter().map(|v| v[g]).fold(f64::INFINITY, f64::min);
        let g_hi = p.iter().map(|v| v[g]).fold(f64::NEG_INFINITY, f64::max);
        for i1 in r1 {
            for i0 in r0.clone() {
                let x = [lat[0][i0], lat[1][i1]];
                if edge_sign(k[0], k[1], x) != inside
                    || edge_sign(k[1], k[2], x) != inside
                    || edge_sign(k[2], k[0], x) != inside
                {
                    continue;
                }
                let along = if n[g] != 0.0 {
                    p[0][g]
                        - (n[a0] * (real[0][i0] - p[0][a0]) + n[a1] * (real[1][i1] - p[0][a1]))
                            / n[g]
                } else {
                    0.5 * (g_lo + g_hi)
                };
                let t = (along.clamp(g_lo, g_hi) - min_g).clamp(0.0, ext_g);
                hits.push((grid.index(i0, i1) as u32, t, sign));
            }
        }
    }
    hits.sort_unstable_by(|x, y| x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)).then(y.2.cmp(&x.2)));
    let mut rays = vec![IntervalList::single(0.0, 0.0); counts[0] * counts[1]];
    for ray in hits.chunk_by(|x, y| x.0 == y.0) {
        rays[ray[0].0 as usize] = intervals(ray);
    }
    rays
}

impl TriDexel {
    /// Tri-dexel model of a closed mesh stock at the nominal `spacing` (m): the grids of [`TriDexel::new`] for
    /// the mesh's bounding box, each ray cast against the mesh (module documentation). The mesh is checked first
    /// ([`TriangleMesh::check_closed`]). [`TriDexel::reset`] restores this stock.
    pub fn from_mesh(mesh: &TriangleMesh, spacing: f64) -> Result<Self, CutterError> {
        let w = mesh.weld()?;
        let stock = StockBox::new(w.min, w.max)?;
        let mut d = TriDexel::new(stock, spacing)?;
        let rays = [0, 1, 2].map(|g| cast_grid(&d, &w, g));
        d.set_initial_rays(rays);
        Ok(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edge_sign_tie_break_is_antisymmetric_and_never_zero() {
        let pts = [[0, 0], [2, 0], [2, 2], [0, 2], [1, 1]];
        for &b in &pts {
            for &c in &pts {
                if b == c {
                    continue;
                }
                for &x in &pts {
                    let s = edge_sign(b, c, x);
                    assert_ne!(s, 0);
                    assert_eq!(s, -edge_sign(c, b, x));
                }
            }
        }
        // X = (1, 1) on the diagonal (0,0)→(2,2): perturbed by (ε, ε²) it lies below it (right of it)
        assert_eq!(edge_sign([0, 0], [2, 2], [1, 1]), -1);
    }

    #[test]
    fn winding_intervals_merge_touching_and_drop_empty() {
        let c = [
            (0, 1.0, 1),
            (0, 2.0, -1),
            (0, 2.0, 1),
            (0, 3.0, -1),
            (0, 4.0, 1),
            (0, 4.0, -1),
            (0, 5.0, 1),
            (0, 6.0, -1),
        ];
        assert_eq!(intervals(&c).as_slice(), &[[1.0, 3.0], [5.0, 6.0]]);
        assert!(intervals(&[]).as_slice().is_empty());
    }
}
