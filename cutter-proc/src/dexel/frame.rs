//! Tool frame in the world frame and the exact chord of a dexel ray through the tool's cylinder (the quadratic of
//! the ray–cylinder intersection, paper §2.1 / ref. 23), shared by the chip-thickness reading
//! ([`chips`](super::chips)) and the material removal ([`removal`](super::removal)).

use nalgebra::{Isometry3, Vector3};

/// Tool frame vectors in the world frame.
#[derive(Debug, Clone, Copy)]
pub(super) struct Frame {
    pub(super) tip: Vector3<f64>,
    pub(super) axis: Vector3<f64>,
    pub(super) xt: Vector3<f64>,
    pub(super) yt: Vector3<f64>,
}

impl Frame {
    pub(super) fn new(iso: &Isometry3<f64>) -> Self {
        let r = iso.rotation;
        Self {
            tip: iso.translation.vector,
            axis: r * Vector3::z(),
            xt: r * Vector3::x(),
            yt: r * Vector3::y(),
        }
    }
    #[inline]
    pub(super) fn tangent(&self, psi: f64) -> Vector3<f64> {
        let (s, c) = psi.sin_cos();
        -s * self.xt + c * self.yt
    }
}

/// [lo, hi] of the ray parameter s for which |ρ(s)| ≤ r, ρ = the part of d0 + s·e perpendicular to `a`.
#[inline]
pub(super) fn chord(
    d0: &Vector3<f64>,
    e: &Vector3<f64>,
    a: &Vector3<f64>,
    r: f64,
) -> Option<(f64, f64)> {
    let ea = e.dot(a);
    let da = d0.dot(a);
    let qa = 1.0 - ea * ea;
    let qb = d0.dot(e) - da * ea;
    let qc = d0.norm_squared() - da * da - r * r;
    if qa < 1e-12 {
        return if qc <= 0.0 {
            Some((f64::NEG_INFINITY, f64::INFINITY))
        } else {
            None
        };
    }
    let disc = qb * qb - qa * qc;
    if disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    Some(((-qb - sq) / qa, (-qb + sq) / qa))
}
