//! Spatial (6D) rigid-body algebra in body coordinates (Featherstone, *Rigid Body Dynamics Algorithms*, ch. 2).
//!
//! Motion vectors are `(ω, v)` (angular velocity, velocity of the frame origin), force vectors are `(n, f)`
//! (moment about the frame origin, force). A placement `parent_from_child` is stored as the rotation `rot`
//! (child axes in parent coordinates) and the child origin `pos` in parent coordinates.

use nalgebra::{Matrix3, Vector3};

/// Rigid transform `parent_from_child`: rotation and child origin, both in parent coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// Child axes expressed in the parent frame.
    pub rot: Matrix3<f64>,
    /// Child origin in the parent frame (m).
    pub pos: Vector3<f64>,
}

impl Default for Placement {
    fn default() -> Self {
        Self::identity()
    }
}

impl Placement {
    /// The identity placement.
    pub fn identity() -> Self {
        Self {
            rot: Matrix3::identity(),
            pos: Vector3::zeros(),
        }
    }
    /// Composition `self ∘ other` (`a_from_b ∘ b_from_c = a_from_c`).
    #[inline]
    pub fn compose(&self, other: &Placement) -> Placement {
        Placement {
            rot: self.rot * other.rot,
            pos: self.pos + self.rot * other.pos,
        }
    }
    /// Inverse transform.
    pub fn inverse(&self) -> Placement {
        let rt = self.rot.transpose();
        Placement {
            rot: rt,
            pos: -(rt * self.pos),
        }
    }
    /// Motion vector from parent to child coordinates: `(Rᵀω, Rᵀ(v + ω × p))`.
    #[inline]
    pub fn motion_to_child(
        &self,
        w: &Vector3<f64>,
        v: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let rt = self.rot.transpose();
        (rt * w, rt * (v + w.cross(&self.pos)))
    }
    /// Force vector from child to parent coordinates: `(R n + p × R f, R f)`.
    #[inline]
    pub fn force_to_parent(
        &self,
        n: &Vector3<f64>,
        f: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let rf = self.rot * f;
        (self.rot * n + self.pos.cross(&rf), rf)
    }
    /// For a joint placement that is a rotation about coordinate axis `k` at the origin (`pos` = 0, `rot` =
    /// [`coordinate_rotation`]): `parent ∘ self`, i.e. [`Placement::compose`] of `parent` with it, without the
    /// products by its zeros and ones (the same values, up to the sign of an exact zero).
    #[inline]
    pub fn composed_after_coordinate(&self, parent: &Placement, k: usize) -> Placement {
        match k {
            0 => self.composed_after::<1, 2>(parent),
            1 => self.composed_after::<2, 0>(parent),
            _ => self.composed_after::<0, 1>(parent),
        }
    }
    #[inline(always)]
    fn composed_after<const I: usize, const J: usize>(&self, parent: &Placement) -> Placement {
        let r = &self.rot;
        let a = &parent.rot;
        let mut rot = *a;
        let (rii, rij, rji, rjj) = (r[(I, I)], r[(I, J)], r[(J, I)], r[(J, J)]);
        for m in 0..3 {
            let (ami, amj) = (a[(m, I)], a[(m, J)]);
            rot[(m, I)] = ami * rii + amj * rji;
            rot[(m, J)] = ami * rij + amj * rjj;
        }
        Placement {
            rot,
            pos: parent.pos,
        }
    }
    /// [`Placement::motion_to_child`] of a rotation about coordinate axis `k` at the origin (as
    /// [`Placement::composed_after_coordinate`]): (Rᵀω, Rᵀv), the same values.
    #[inline]
    pub fn motion_to_child_coordinate(
        &self,
        k: usize,
        w: &Vector3<f64>,
        v: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        match k {
            0 => self.plane_mul::<1, 2, true>(w, v),
            1 => self.plane_mul::<2, 0, true>(w, v),
            _ => self.plane_mul::<0, 1, true>(w, v),
        }
    }
    /// [`Placement::force_to_parent`] of a rotation about coordinate axis `k` at the origin: (R n, R f), the
    /// same values.
    #[inline]
    pub fn force_to_parent_coordinate(
        &self,
        k: usize,
        n: &Vector3<f64>,
        f: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        match k {
            0 => self.plane_mul::<1, 2, false>(n, f),
            1 => self.plane_mul::<2, 0, false>(n, f),
            _ => self.plane_mul::<0, 1, false>(n, f),
        }
    }
    /// (R·a, R·b), or (Rᵀ·a, Rᵀ·b) with `T`, for R a rotation in the plane of axes (I, J) (the third axis
    /// k: R_kk = 1, the other entries of row and column k zero): the two products of each turned component,
    /// summed as the full product sums them (its other terms are exact zeros), and the k component as it is.
    #[inline(always)]
    fn plane_mul<const I: usize, const J: usize, const T: bool>(
        &self,
        a: &Vector3<f64>,
        b: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let r = &self.rot;
        let (rii, rjj) = (r[(I, I)], r[(J, J)]);
        let (rij, rji) = if T {
            (r[(J, I)], r[(I, J)])
        } else {
            (r[(I, J)], r[(J, I)])
        };
        let turn = |v: &Vector3<f64>| {
            let mut out = *v;
            out[I] = rii * v[I] + rij * v[J];
            out[J] = rji * v[I] + rjj * v[J];
            out
        };
        (turn(a), turn(b))
    }
    /// The 6×6 motion transform child_X_parent (rows/cols ordered (ω, v)).
    pub fn motion_matrix_to_child(&self) -> nalgebra::Matrix6<f64> {
        let rt = self.rot.transpose();
        let mut x = nalgebra::Matrix6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&rt);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&rt);
        // v_c = Rᵀ v + Rᵀ (ω × p) = Rᵀ v − Rᵀ [p]× ω
        x.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(-(rt * skew(&self.pos))));
        x
    }
}

/// Skew-symmetric cross-product matrix `[a]×`.
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Rotation by `angle` (rad) about the unit `axis` (Rodrigues).
#[inline]
pub fn axis_angle(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let k = skew(axis);
    Matrix3::identity() + k * s + k * k * (1.0 - c)
}

/// [`axis_angle`] about coordinate axis `k` (0 = x, 1 = y, 2 = z), written out: the elementary rotation with
/// exactly the entries Rodrigues' formula rounds to (its diagonal 1 − (1 − cos), its zeros and ones exact),
/// without its two matrix products.
#[inline]
pub fn coordinate_rotation(k: usize, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let c1 = 1.0 - (1.0 - c);
    match k {
        0 => Matrix3::new(1.0, 0.0, 0.0, 0.0, c1, -s, 0.0, s, c1),
        1 => Matrix3::new(c1, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c1),
        _ => Matrix3::new(c1, -s, 0.0, s, c1, 0.0, 0.0, 0.0, 1.0),
    }
}

/// Rigid-body inertia about a body frame origin: mass, first moment `m c` and rotational inertia about the origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyInertia {
    /// Mass (kg).
    pub mass: f64,
    /// First moment of mass `m·c` (kg·m), c = centre of mass in body coordinates.
    pub first_moment: Vector3<f64>,
    /// Rotational inertia about the body origin (kg·m²).
    pub inertia_origin: Matrix3<f64>,
}

impl BodyInertia {
    /// No mass.
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            first_moment: Vector3::zeros(),
            inertia_origin: Matrix3::zeros(),
        }
    }
    /// From mass, centre of mass and inertia about the centre of mass (parallel-axis theorem).
    pub fn from_com(mass: f64, com: Vector3<f64>, inertia_com: Matrix3<f64>) -> Self {
        let io = inertia_com + mass * (Matrix3::identity() * com.dot(&com) - com * com.transpose());
        Self {
            mass,
            first_moment: mass * com,
            inertia_origin: io,
        }
    }
    /// Centre of mass (body coordinates); origin when massless.
    pub fn com(&self) -> Vector3<f64> {
        if self.mass > 0.0 {
            self.first_moment / self.mass
        } else {
            Vector3::zeros()
        }
    }
    /// Same inertia expressed in a parent frame: `parent_from_self` placement.
    pub fn transformed(&self, parent_from_self: &Placement) -> Self {
        let c = self.com();
        let ic =
            self.inertia_origin - self.mass * (Matrix3::identity() * c.dot(&c) - c * c.transpose());
        let r = parent_from_self.rot;
        BodyInertia::from_com(
            self.mass,
            parent_from_self.pos + r * c,
            r * ic * r.transpose(),
        )
    }
    /// Sum of two inertias expressed in the same frame.
    pub fn add(&self, other: &BodyInertia) -> Self {
        Self {
            mass: self.mass + other.mass,
            first_moment: self.first_moment + other.first_moment,
            inertia_origin: self.inertia_origin + other.inertia_origin,
        }
    }
    /// Spatial momentum / force `I·(ω, v)` = `(I_o ω + h × v, m v − h × ω)`.
    #[inline]
    pub fn mul(&self, w: &Vector3<f64>, v: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let h = &self.first_moment;
        (
            self.inertia_origin * w + h.cross(v),
            v * self.mass - h.cross(w),
        )
    }
    /// The 6×6 spatial inertia matrix (rows/cols ordered (ω, v)).
    pub fn matrix(&self) -> nalgebra::Matrix6<f64> {
        let mut m = nalgebra::Matrix6::zeros();
        let hx = skew(&self.first_moment);
        m.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&self.inertia_origin);
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&hx);
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-hx));
        m.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(Matrix3::identity() * self.mass));
        m
    }
}
