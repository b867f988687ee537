//! Export of the machined workpiece as a closed triangle surface (binary STL) built from the z-dexels.
//!
//! Each z-ray stands for a column of cross-section s_x·s_y; each material interval [a, b] of a column gives a
//! top face at z = b and a bottom face at z = a, and the side faces between two neighbouring columns are the
//! z-ranges where one has material and the other has not (the stock boundary counts as empty). The surface is
//! closed (it bounds exactly the union of the columns: exact in z, a staircase of pitch s in x and y), so its
//! divergence-theorem volume equals the z-grid volume — this is what the tests check.

use std::io::Write;
use std::path::Path;

use crate::error::CutterError;

use super::grid::TriDexel;

/// One triangle: outward unit normal and three vertices (m, world, f32 as in STL).
pub type Triangle = [[f32; 3]; 4];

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

fn quad(tris: &mut Vec<Triangle>, n: [f32; 3], p: [[f64; 3]; 4]) {
    let v = p.map(|q| q.map(|c| c as f32));
    tris.push([n, v[0], v[1], v[2]]);
    tris.push([n, v[0], v[2], v[3]]);
}

impl TriDexel {
    /// The closed staircase surface of the z-dexels (counter-clockwise seen from outside).
    pub fn surface_triangles(&self) -> Vec<Triangle> {
        let g = self.grid(2);
        let [nx, ny] = g.counts;
        let s = self.spacing();
        let min = self.stock().min;
        let z0 = min[2];
        let mut tris = Vec::new();
        let mut diff = Vec::new();
        let empty: [[f32; 2]; 0] = [];
        for j in 0..ny {
            for i in 0..nx {
                let x0 = min[0] + i as f64 * s[0];
                let x1 = x0 + s[0];
                let y0 = min[1] + j as f64 * s[1];
                let y1 = y0 + s[1];
                let col = g.ray(i, j).as_slice();
                for &[a, b] in col {
                    let (za, zb) = (z0 + f64::from(a), z0 + f64::from(b));
                    quad(
                        &mut tris,
                        [0.0, 0.0, 1.0],
                        [[x0, y0, zb], [x1, y0, zb], [x1, y1, zb], [x0, y1, zb]],
                    );
                    quad(
                        &mut tris,
                        [0.0, 0.0, -1.0],
                        [[x0, y0, za], [x0, y1, za], [x1, y1, za], [x1, y0, za]],
                    );
                }
                // the four sides: faces where this column has material and the neighbour has not
                let nbrs = [
                    (i + 1 < nx).then(|| g.ray(i + 1, j).as_slice()),
                    (i > 0).then(|| g.ray(i - 1, j).as_slice()),
                    (j + 1 < ny).then(|| g.ray(i, j + 1).as_slice()),
                    (j > 0).then(|| g.ray(i, j - 1).as_slice()),
                ];
                for (side, nb) in nbrs.iter().enumerate() {
                    difference(col, nb.unwrap_or(&empty), &mut diff);
                    for &[a, b] in &diff {
                        let (za, zb) = (z0 + f64::from(a), z0 + f64::from(b));
                        match side {
                            0 => quad(
                                &mut tris,
                                [1.0, 0.0, 0.0],
                                [[x1, y0, za], [x1, y1, za], [x1, y1, zb], [x1, y0, zb]],
                            ),
                            1 => quad(
                                &mut tris,
                                [-1.0, 0.0, 0.0],
                                [[x0, y0, za], [x0, y0, zb], [x0, y1, zb], [x0, y1, za]],
                            ),
                            2 => quad(
                                &mut tris,
                                [0.0, 1.0, 0.0],
                                [[x0, y1, za], [x0, y1, zb], [x1, y1, zb], [x1, y1, za]],
                            ),
                            _ => quad(
                                &mut tris,
                                [0.0, -1.0, 0.0],
                                [[x0, y0, za], [x1, y0, za], [x1, y0, zb], [x0, y0, zb]],
                            ),
                        }
                    }
                }
            }
        }
        tris
    }

    /// Write the surface as binary STL to `w`.
    pub fn write_stl_to(&self, w: &mut impl Write) -> std::io::Result<()> {
        let tris = self.surface_triangles();
        let mut header = [0u8; 80];
        let text = b"cutter-proc tri-dexel workpiece (m)";
        header[..text.len()].copy_from_slice(text);
        w.write_all(&header)?;
        w.write_all(&(tris.len() as u32).to_le_bytes())?;
        for t in &tris {
            for v in t {
                for c in v {
                    w.write_all(&c.to_le_bytes())?;
                }
            }
            w.write_all(&[0, 0])?;
        }
        Ok(())
    }

    /// Write the surface as a binary STL file (coordinates in m).
    pub fn write_stl(&self, path: &Path) -> Result<(), CutterError> {
        let io = |source| CutterError::Io {
            path: path.display().to_string(),
            source,
        };
        let file = std::fs::File::create(path).map_err(io)?;
        let mut w = std::io::BufWriter::new(file);
        self.write_stl_to(&mut w).map_err(io)?;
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
