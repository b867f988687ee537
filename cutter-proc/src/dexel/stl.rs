//! Export of the machined workpiece as a closed, manifold triangle surface (binary STL) built from the z-dexels.
//!
//! Each z-ray stands for a column of cross-section s_x·s_y; each material interval [a, b] of a column gives a
//! top face at z = b and a bottom face at z = a, and the side faces between two neighbouring columns are the
//! z-ranges where one has material and the other has not (the stock boundary counts as empty). The surface
//! bounds exactly the union of the columns (exact in z, a staircase of pitch s in x and y), so its
//! divergence-theorem volume equals the z-grid volume.
//!
//! Watertight and manifold — every edge shared by exactly two triangles, in opposite directions, after vertex
//! merging — by construction:
//! - no T-junction: a side face is a rectangle whose two vertical edges carry every z at which any of the four
//!   columns around that vertical line starts or ends an interval (a zipper triangulation between the two
//!   chains), so the faces meeting along a vertical line split it at the same points; horizontal edges are
//!   whole cell sides on both of their faces;
//! - no edge of four faces: where two diagonal columns hold material over a z-range that the other two lack
//!   (a checkerboard around a vertical line), that range is added to one of the empty columns (the one with
//!   the lower index), repeated until none is left — the part grows by at most one cell there;
//! - every corner of the grid is computed from its index (x_i = x_min + i·s_x), so the faces of neighbouring
//!   cells share bit-identical vertices in f32; interval ends are rounded to [`Z_QUANTUM`] (1 µm) first, so
//!   that two distinct heights never fall on the same f32 far from the origin.
//!
//! Frame and units of the file: [`StlFrame`] (the optimiser's results: mm in the job's program frame).

use std::io::{Seek, SeekFrom, Write};
use std::path::Path;

use nalgebra::{Isometry3, Point3};

use crate::error::CutterError;

use super::grid::TriDexel;

/// One triangle: outward unit normal and three vertices (f32 as in STL, in the [`StlFrame`]).
pub type Triangle = [[f32; 3]; 4];

/// Frame and unit of an STL file: p_file = scale · (frame_from_world · p_world).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StlFrame {
    /// The file's frame in the world (inverse placement); identity: the world frame.
    pub frame_from_world: Isometry3<f64>,
    /// File units per metre (1e3: mm).
    pub scale: f64,
}

impl StlFrame {
    /// Metres in the world frame.
    pub fn world_m() -> Self {
        Self {
            frame_from_world: Isometry3::identity(),
            scale: 1.0,
        }
    }

    /// Millimetres in the frame placed in the world by `world_from_frame` (a job's program frame).
    pub fn mm_in(world_from_frame: &Isometry3<f64>) -> Self {
        Self {
            frame_from_world: world_from_frame.inverse(),
            scale: 1e3,
        }
    }

    fn point(&self, p: [f64; 3]) -> [f32; 3] {
        let q = self.frame_from_world * Point3::from(p);
        [q.x, q.y, q.z].map(|c| (c * self.scale) as f32)
    }

    fn normal(&self, n: [f64; 3]) -> [f32; 3] {
        let v = self.frame_from_world.rotation * nalgebra::Vector3::from(n);
        [v.x as f32, v.y as f32, v.z as f32]
    }
}

/// Parts of `a` not covered by `b` (both sorted, disjoint).
fn difference(a: &[[f32; 2]], b: &[[f32; 2]], out: &mut Vec<[f32; 2]>) {
    out.clear();
    for &[mut lo, hi] in a {
        for &[c, d] in b {
            if d <= lo {
                continue;
            }
            if c >= hi {
                break;
            }
            if c > lo {
                out.push([lo, c]);
            }
            lo = lo.max(d);
            if lo >= hi {
                break;
            }
        }
        if lo < hi {
            out.push([lo, hi]);
        }
    }
}

/// Intersection of two sorted, disjoint interval lists.
fn intersection(a: &[[f32; 2]], b: &[[f32; 2]]) -> Vec<[f32; 2]> {
    let mut out = Vec::new();
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        let lo = a[i][0].max(b[j][0]);
        let hi = a[i][1].min(b[j][1]);
        if lo < hi {
            out.push([lo, hi]);
        }
        if a[i][1] < b[j][1] {
            i += 1;
        } else {
            j += 1;
        }
    }
    out
}

/// Union of two sorted, disjoint interval lists (touching intervals merged).
fn union(a: &[[f32; 2]], b: &[[f32; 2]]) -> Vec<[f32; 2]> {
    let mut all: Vec<[f32; 2]> = a.iter().chain(b).copied().collect();
    all.sort_by(|x, y| x[0].total_cmp(&y[0]));
    let mut out: Vec<[f32; 2]> = Vec::with_capacity(all.len());
    for iv in all {
        match out.last_mut() {
            Some(last) if iv[0] <= last[1] => last[1] = last[1].max(iv[1]),
            _ => out.push(iv),
        }
    }
    out
}

/// A vertical line of the grid (corner indices i, j).
type Line = (usize, usize);
/// A column's material intervals.
type Column<'a> = &'a [[f32; 2]];

/// The z quantum of the surface (m): interval ends are rounded to multiples of it, so that two distinct ends
/// stay distinct in f32 far from the origin (1 µm is 8 f32 steps at 1.5 m in mm).
pub const Z_QUANTUM: f64 = 1e-6;

/// A column's intervals with their ends rounded to [`Z_QUANTUM`] (empty ones dropped, touching ones merged).
fn quantized(col: &[[f32; 2]]) -> Vec<[f32; 2]> {
    let q = |z: f32| ((f64::from(z) / Z_QUANTUM).round() * Z_QUANTUM) as f32;
    let mut out: Vec<[f32; 2]> = Vec::with_capacity(col.len());
    for &[a, b] in col {
        let (a, b) = (q(a), q(b));
        if b <= a {
            continue;
        }
        match out.last_mut() {
            Some(last) if a <= last[1] => last[1] = last[1].max(b),
            _ => out.push([a, b]),
        }
    }
    out
}

/// The columns' intervals with every checkerboard around a vertical line filled (module doc).
fn without_checkerboards(mut cols: Vec<Vec<[f32; 2]>>, nx: usize, ny: usize) -> Vec<Vec<[f32; 2]>> {
    let at = |i: usize, j: usize| j * nx + i;
    let mut diff = Vec::new();
    loop {
        let mut changed = false;
        for j in 1..ny {
            for i in 1..nx {
                // Around the line (i, j): a = (i-1, j-1), b = (i, j-1), c = (i, j), d = (i-1, j).
                let [a, b, c, d] = [at(i - 1, j - 1), at(i, j - 1), at(i, j), at(i - 1, j)];
                for (p, q, r, t, fill) in [(a, c, b, d, b), (b, d, a, c, a)] {
                    let both = intersection(&cols[p], &cols[q]);
                    if both.is_empty() {
                        continue;
                    }
                    let others = union(&cols[r], &cols[t]);
                    difference(&both, &others, &mut diff);
                    if !diff.is_empty() {
                        cols[fill] = union(&cols[fill], &diff);
                        changed = true;
                    }
                }
            }
        }
        if !changed {
            return cols;
        }
    }
}

/// The triangles of a side face between its vertical lines L and R, from the z breaks `lz` and `rz` on each
/// (ascending, from the face's bottom to its top): a zipper that always climbs the chain whose next break is
/// lower (R on a tie), each triangle (L at p, R at q, the next break of the chain climbed).
fn zipper(
    nf: [f32; 3],
    (l, lz): (Line, &[f32]),
    (r, rz): (Line, &[f32]),
    corner: &impl Fn(usize, usize, f32) -> [f32; 3],
    emit: &mut impl FnMut(Triangle),
) {
    let (mut p, mut q) = (0, 0);
    while p + 1 < lz.len() || q + 1 < rz.len() {
        let up_right = p + 1 >= lz.len() || (q + 1 < rz.len() && rz[q + 1] <= lz[p + 1]);
        let (vl, vr) = (corner(l.0, l.1, lz[p]), corner(r.0, r.1, rz[q]));
        let next = if up_right {
            q += 1;
            corner(r.0, r.1, rz[q])
        } else {
            p += 1;
            corner(l.0, l.1, lz[p])
        };
        emit([nf, vl, vr, next]);
    }
}

impl TriDexel {
    /// The closed, manifold staircase surface of the z-dexels (counter-clockwise seen from outside), in
    /// `frame` (module doc).
    pub fn surface_triangles(&self, frame: &StlFrame) -> Vec<Triangle> {
        let mut tris = Vec::new();
        self.for_each_triangle(frame, |t| tris.push(t));
        tris
    }

    /// The triangles of [`TriDexel::surface_triangles`], in the same order, handed to `emit` one by one instead
    /// of collected: the tops and bottoms of every column, then its side faces column by column. What is held
    /// is the columns' intervals and the z breaks of the vertical lines, not the triangles (a long program's
    /// part has tens of millions).
    pub fn for_each_triangle(&self, frame: &StlFrame, mut emit: impl FnMut(Triangle)) {
        let g = self.grid(2);
        let [nx, ny] = g.counts;
        let s = self.spacing();
        let min = self.stock().min;
        let z0 = min[2];
        let cols = without_checkerboards(
            (0..ny)
                .flat_map(|j| (0..nx).map(move |i| (i, j)))
                .map(|(i, j)| quantized(g.ray(i, j).as_slice()))
                .collect(),
            nx,
            ny,
        );
        let col = |i: usize, j: usize| -> &[[f32; 2]] { &cols[j * nx + i] };
        let corner = |i: usize, j: usize, z: f32| -> [f32; 3] {
            frame.point([
                min[0] + i as f64 * s[0],
                min[1] + j as f64 * s[1],
                z0 + f64::from(z),
            ])
        };
        let mut quad = |n: [f64; 3], v: [[f32; 3]; 4]| {
            let n = frame.normal(n);
            emit([n, v[0], v[1], v[2]]);
            emit([n, v[0], v[2], v[3]]);
        };
        for j in 0..ny {
            for i in 0..nx {
                for &[a, b] in col(i, j) {
                    quad(
                        [0.0, 0.0, 1.0],
                        [
                            corner(i, j, b),
                            corner(i + 1, j, b),
                            corner(i + 1, j + 1, b),
                            corner(i, j + 1, b),
                        ],
                    );
                    quad(
                        [0.0, 0.0, -1.0],
                        [
                            corner(i, j, a),
                            corner(i, j + 1, a),
                            corner(i + 1, j + 1, a),
                            corner(i + 1, j, a),
                        ],
                    );
                }
            }
        }
        // Every z at which a column around the vertical line (i, j) starts or ends an interval.
        let mut breaks: Vec<Vec<f32>> = Vec::with_capacity((nx + 1) * (ny + 1));
        for j in 0..=ny {
            for i in 0..=nx {
                let mut z: Vec<f32> = Vec::new();
                for (di, dj) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    if i >= di && j >= dj && i - di < nx && j - dj < ny {
                        z.extend(col(i - di, j - dj).iter().flatten());
                    }
                }
                z.sort_by(f32::total_cmp);
                z.dedup();
                breaks.push(z);
            }
        }
        let mut diff = Vec::new();
        let (mut lz, mut rz) = (Vec::new(), Vec::new());
        for j in 0..ny {
            for i in 0..nx {
                let c = col(i, j);
                // The four sides, with their vertical lines L, R in counter-clockwise order seen from outside.
                let nbrs: [(Option<Column>, [f64; 3], Line, Line); 4] = [
                    (
                        (i + 1 < nx).then(|| col(i + 1, j)),
                        [1.0, 0.0, 0.0],
                        (i + 1, j),
                        (i + 1, j + 1),
                    ),
                    (
                        (i > 0).then(|| col(i - 1, j)),
                        [-1.0, 0.0, 0.0],
                        (i, j + 1),
                        (i, j),
                    ),
                    (
                        (j + 1 < ny).then(|| col(i, j + 1)),
                        [0.0, 1.0, 0.0],
                        (i + 1, j + 1),
                        (i, j + 1),
                    ),
                    (
                        (j > 0).then(|| col(i, j - 1)),
                        [0.0, -1.0, 0.0],
                        (i, j),
                        (i + 1, j),
                    ),
                ];
                for (nb, n, l, r) in nbrs {
                    difference(c, nb.unwrap_or(&[]), &mut diff);
                    for &[a, b] in &diff {
                        let chain = |(i, j): Line, out: &mut Vec<f32>| {
                            out.clear();
                            out.extend(
                                breaks[j * (nx + 1) + i]
                                    .iter()
                                    .copied()
                                    .filter(|z| *z >= a && *z <= b),
                            );
                        };
                        chain(l, &mut lz);
                        chain(r, &mut rz);
                        zipper(frame.normal(n), (l, &lz), (r, &rz), &corner, &mut emit);
                    }
                }
            }
        }
    }

    /// Write the surface as binary STL to `w`, in `frame`: the triangles streamed as they are made, their
    /// count written over its placeholder at the end (hence `Seek`). More than 2³² − 1 triangles (the format's
    /// limit) is an error.
    pub fn write_stl_to(
        &self,
        w: &mut (impl Write + Seek),
        frame: &StlFrame,
    ) -> std::io::Result<()> {
        let mut header = [0u8; 80];
        let text = if frame.scale == 1e3 {
            &b"cutter-proc tri-dexel workpiece (mm)"[..]
        } else {
            &b"cutter-proc tri-dexel workpiece"[..]
        };
        header[..text.len()].copy_from_slice(text);
        let start = w.stream_position()?;
        w.write_all(&header)?;
        w.write_all(&0u32.to_le_bytes())?;
        let mut count = 0u64;
        let mut failed = None;
        let mut record = [0u8; 50];
        self.for_each_triangle(frame, |t| {
            if failed.is_some() {
                return;
            }
            for (k, c) in t.iter().flatten().enumerate() {
                record[4 * k..4 * k + 4].copy_from_slice(&c.to_le_bytes());
            }
            count += 1;
            if let Err(e) = w.write_all(&record) {
                failed = Some(e);
            }
        });
        if let Some(e) = failed {
            return Err(e);
        }
        let n = u32::try_from(count).map_err(|_| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!(
                    "{count} triangles exceed the binary STL limit of {}",
                    u32::MAX
                ),
            )
        })?;
        let end = w.stream_position()?;
        w.seek(SeekFrom::Start(start + 80))?;
        w.write_all(&n.to_le_bytes())?;
        w.seek(SeekFrom::Start(end))?;
        Ok(())
    }

    /// Write the surface as a binary STL file, in `frame`.
    pub fn write_stl(&self, path: &Path, frame: &StlFrame) -> Result<(), CutterError> {
        let io = |source| CutterError::Io {
            path: path.display().to_string(),
            source,
        };
        let file = std::fs::File::create(path).map_err(io)?;
        let mut w = std::io::BufWriter::new(file);
        self.write_stl_to(&mut w, frame).map_err(io)?;
        w.flush().map_err(io)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn difference_of_interval_lists() {
        let mut out = Vec::new();
        difference(&[[0.0, 10.0]], &[[2.0, 3.0], [5.0, 12.0]], &mut out);
        assert_eq!(out, vec![[0.0, 2.0], [3.0, 5.0]]);
        difference(&[[0.0, 1.0], [4.0, 6.0]], &[], &mut out);
        assert_eq!(out, vec![[0.0, 1.0], [4.0, 6.0]]);
        difference(&[[0.0, 1.0]], &[[-1.0, 2.0]], &mut out);
        assert!(out.is_empty());
    }
}
