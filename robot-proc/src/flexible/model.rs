//! Flexible multibody model of a 6-axis serial robot (paper §2.1, Eq. 1): the extended kinematic chain of
//! 6 actuated (prescribed) joints, 6 tri-axial virtual joints (VJM, 18 torsional spring-dampers) and 2
//! corotational Euler–Bernoulli beams (arm and forearm, 12 deformation DOF) — 30 free DOF in all.
//!
//! Chain order (each entry a 1-DOF joint carrying an optional rigid body):
//! for i = 1..6: actuated joint i (about z_i of the modified-DH frame) → virtual rotations about z_i (axial),
//! x_i, y_i (tilts) → link i body; if link i is a flexible beam: 3 translations then 3 rotations of the
//! distal node, about the beam axes (x_b along the beam, z_b ⟂ x_b in the plane of z_i), placed at the beam end.
//! The free DOF vector `x` follows the chain order. The link mass is lumped on the proximal (corotated) frame,
//! except a distal lump (mass + rotary inertia) carried by the beam's distal node: without it the node rotations
//! and the next joint's virtual rotations (same point, nothing between them) would be kinematically identical
//! and the mass matrix singular.
//! Beam stiffness: cantilever of the distal node relative to the proximal frame: EA/L, GJ/L,
//! [12EI/L³, ∓6EI/L²; ∓6EI/L², 4EI/L] (signs from the rotation-slope convention of each bending plane).

use nalgebra::{
    Isometry3, Matrix3, SMatrix, SVector, Translation3, UnitQuaternion, Vector3, Vector6,
};

use super::params::{parse_model_file, BeamFile, IntegratorParams, ModelFile};
use super::spatial::{BodyInertia, Placement};
use crate::error::RobotError;

/// Number of actuated (prescribed) joints.
pub const N_ACT: usize = 6;
/// Number of free (flexible) DOF: 6 × 3 joint rotations + 2 × 6 beam deformations.
pub const N_FREE: usize = 30;
/// Number of 1-DOF joints in the extended chain.
pub const N_CHAIN: usize = N_ACT + N_FREE;

/// Free-DOF vector (rad for rotations, m for translations).
pub type FreeVector = SVector<f64, N_FREE>;
/// Free-DOF square matrix.
pub type FreeMatrix = SMatrix<f64, N_FREE, N_FREE>;
/// Chain-coordinate vector.
pub type ChainVector = SVector<f64, N_CHAIN>;
/// Chain-coordinate square matrix.
pub type ChainMatrix = SMatrix<f64, N_CHAIN, N_CHAIN>;

/// Motion type of a chain joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about `axis`.
    Revolute,
    /// Translation along `axis`.
    Prismatic,
}

/// Which generalised coordinate drives a chain joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Coordinate {
    /// Actuated joint k (0-based), prescribed by the inverse kinematics.
    Actuated(usize),
    /// Free DOF k (0-based index into `x`).
    Free(usize),
}

/// One 1-DOF joint of the extended chain and the rigid body it carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainJoint {
    /// `parent_body_from_joint` before the joint's own motion.
    pub placement: Placement,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Unit axis in the joint (= child body) frame.
    pub axis: Vector3<f64>,
    /// Driving coordinate.
    pub coord: Coordinate,
    /// Rigid body fixed to the child frame (zero for massless virtual joints).
    pub inertia: BodyInertia,
    /// For a revolute joint about a coordinate axis of its frame (`axis` exactly x, y or z: every actuated
    /// and virtual joint), that axis (0, 1, 2): its rotation is the elementary one, built from sin q and
    /// cos q directly (the same values as Rodrigues' formula, fewer operations); `None` otherwise.
    pub coordinate_axis: Option<usize>,
    /// Whether `placement.rot` is the identity (every free joint), so the joint's rotation is its own.
    pub unrotated: bool,
    /// `coordinate_axis` when the placement is moreover the identity (`pos` = 0 too: the virtual joints and
    /// the beams' node rotations about coordinate axes): the joint's placement is then an elementary rotation
    /// at the origin, which the recursions compose and transform vectors by with fewer operations
    /// ([`super::spatial::Placement::composed_after_coordinate`]).
    pub elementary: Option<usize>,
}

impl ChainJoint {
    fn new(
        placement: Placement,
        kind: JointKind,
        axis: Vector3<f64>,
        coord: Coordinate,
        inertia: BodyInertia,
    ) -> Self {
        let coordinate_axis = match kind {
            JointKind::Revolute => [Vector3::x(), Vector3::y(), Vector3::z()]
                .iter()
                .position(|e| *e == axis),
            JointKind::Prismatic => None,
        };
        let unrotated = placement.rot == Matrix3::identity();
        Self {
            placement,
            kind,
            axis,
            coord,
            inertia,
            coordinate_axis,
            unrotated,
            elementary: coordinate_axis.filter(|_| unrotated && placement.pos == Vector3::zeros()),
        }
    }
}

/// One modified-DH row in SI (rad, m).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MdhRow {
    /// α_{i-1} (rad).
    pub alpha: f64,
    /// a_{i-1} (m).
    pub a: f64,
    /// d_i (m).
    pub d: f64,
    /// θ offset (rad).
    pub offset: f64,
}

/// Immutable, validated flexible robot model (SI units).
#[derive(Debug, Clone)]
pub struct FlexibleModel {
    /// Robot name from the file.
    pub name: String,
    /// Gravity in the world frame (m/s²).
    pub gravity: Vector3<f64>,
    /// Placement of modified-DH frame 0 in the world.
    pub world_from_base: Isometry3<f64>,
    /// TCP in the flange (frame 6).
    pub flange_from_tcp: Isometry3<f64>,
    /// Modified-DH table.
    pub mdh: [MdhRow; N_ACT],
    /// Joint ranges [min, max] (rad).
    pub joint_range: [[f64; 2]; N_ACT],
    /// Maximal joint speeds (rad/s).
    pub max_speed: [f64; N_ACT],
    /// Maximal joint accelerations (rad/s²), where the model file gives them.
    pub max_acceleration: [Option<f64>; N_ACT],
    /// Seed of the first inverse-kinematics solve (rad).
    pub home: Vector6<f64>,
    /// Extended chain (length `N_CHAIN`).
    pub chain: Vec<ChainJoint>,
    /// TCP in the last chain body frame (the flange).
    pub last_from_tcp: Placement,
    /// Stiffness of the free DOF (block diagonal, N·m/rad, N/m, N/rad).
    pub stiffness: FreeMatrix,
    /// Damping of the free DOF (block diagonal, N·m·s/rad …).
    pub damping: FreeMatrix,
    /// Name of each free DOF, e.g. `"J2 axial"`, `"arm uy"`.
    pub free_names: Vec<String>,
    /// Chain index of each free DOF.
    pub free_index: [usize; N_FREE],
    /// Chain index of each actuated joint.
    pub act_index: [usize; N_ACT],
    /// Total moving mass including the payload (kg).
    pub total_mass: f64,
    /// Integrator settings of the model file's `[integrator]` section (defaults when absent), validated.
    pub integrator: IntegratorParams,
}

/// The bundled Stäubli TX200 model file.
pub const TX200_TOML: &str = include_str!("../../models/tx200.toml");

fn bad(
    name: impl Into<String>,
    value: impl std::fmt::Display,
    reason: impl Into<String>,
) -> RobotError {
    RobotError::InvalidParameter {
        name: name.into(),
        value: value.to_string(),
        reason: reason.into(),
    }
}

fn finite_all(name: &str, v: &[f64]) -> Result<(), RobotError> {
    match v.iter().find(|x| !x.is_finite()) {
        Some(x) => Err(bad(name, x, "must be finite")),
        None => Ok(()),
    }
}

fn inertia_matrix(name: &str, i: &[f64; 6]) -> Result<Matrix3<f64>, RobotError> {
    finite_all(name, i)?;
    let m = Matrix3::new(i[0], i[3], i[4], i[3], i[1], i[5], i[4], i[5], i[2]);
    let e = m.symmetric_eigenvalues();
    let emax = e.max();
    if e.min() <= 0.0 {
        return Err(bad(
            name,
            format!("{i:?}"),
            "inertia must be symmetric positive definite",
        ));
    }
    // Triangle inequality of principal moments (a physical rigid body): I1 + I2 ≥ I3.
    if e.sum() - emax < emax * (1.0 - 1e-9) {
        return Err(bad(
            name,
            format!("{i:?}"),
            "principal moments violate the triangle inequality",
        ));
    }
    Ok(m)
}

fn spd3(name: &str, m: &[[f64; 3]; 3], allow_semi: bool) -> Result<Matrix3<f64>, RobotError> {
    let flat: Vec<f64> = m.iter().flatten().copied().collect();
    finite_all(name, &flat)?;
    let k = Matrix3::from_fn(|r, c| m[r][c]);
    if (k - k.transpose()).abs().max() > 1e-9 * k.abs().max() {
        return Err(bad(name, format!("{m:?}"), "must be symmetric"));
    }
    let emin = k.symmetric_eigenvalues().min();
    if (allow_semi && emin < 0.0) || (!allow_semi && emin <= 0.0) {
        let what = if allow_semi {
            "positive semi-definite"
        } else {
            "positive definite"
        };
        return Err(bad(name, format!("{m:?}"), format!("must be {what}")));
    }
    Ok(k)
}

fn positive(name: &str, v: f64) -> Result<f64, RobotError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(bad(name, v, "must be positive and finite"))
    }
}

fn rpy(deg: &[f64; 3]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(
        deg[0].to_radians(),
        deg[1].to_radians(),
        deg[2].to_radians(),
    )
}

fn mm(v: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2]) * 1e-3
}

/// Cantilever stiffness of the distal node in beam axes, DOF order (ux, uy, uz, θx, θy, θz).
pub fn beam_stiffness(
    l: f64,
    e: f64,
    g: f64,
    a: f64,
    iy: f64,
    iz: f64,
    j: f64,
) -> SMatrix<f64, 6, 6> {
    let mut k = SMatrix::<f64, 6, 6>::zeros();
    k[(0, 0)] = e * a / l;
    k[(3, 3)] = g * j / l;
    // Bending in the x–y plane (about z): slope dv/dx = +θz.
    k[(1, 1)] = 12.0 * e * iz / l.powi(3);
    k[(1, 5)] = -6.0 * e * iz / l.powi(2);
    k[(5, 1)] = k[(1, 5)];
    k[(5, 5)] = 4.0 * e * iz / l;
    // Bending in the x–z plane (about y): slope dw/dx = −θy.
    k[(2, 2)] = 12.0 * e * iy / l.powi(3);
    k[(2, 4)] = 6.0 * e * iy / l.powi(2);
    k[(4, 2)] = k[(2, 4)];
    k[(4, 4)] = 4.0 * e * iy / l;
    k
}

impl FlexibleModel {
    /// The bundled Stäubli TX200 model (`models/tx200.toml`).
    pub fn tx200_default() -> Result<Self, RobotError> {
        Self::from_toml_str(TX200_TOML, "models/tx200.toml")
    }

    /// Load and validate a model file from disk; a flexibility file (a TOML naming a URDF, [`super::urdf`])
    /// is read with its URDF.
    pub fn from_file(path: &std::path::Path) -> Result<Self, RobotError> {
        let text = std::fs::read_to_string(path).map_err(|source| RobotError::Io {
            path: path.display().to_string(),
            source,
        })?;
        if super::urdf::is_flexibility_file(&text) {
            return super::urdf::model_from_flexibility_path(path);
        }
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Parse and validate model-file text; `file` names the source in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, RobotError> {
        let f = parse_model_file(text, file)?;
        Self::from_model_file(&f)
    }

    /// Validate a parsed model file and build the extended chain (SI).
    pub fn from_model_file(f: &ModelFile) -> Result<Self, RobotError> {
        if f.joints.len() != N_ACT {
            return Err(bad(
                "joints",
                f.joints.len(),
                "exactly 6 [[joints]] entries are required",
            ));
        }
        if f.links.len() != N_ACT {
            return Err(bad(
                "links",
                f.links.len(),
                "exactly 6 [[links]] entries are required",
            ));
        }
        f.integrator.validate().map_err(|e| match e {
            RobotError::InvalidParameter {
                name,
                value,
                reason,
            } => RobotError::InvalidParameter {
                name: format!("integrator.{name}"),
                value,
                reason,
            },
            other => other,
        })?;
        finite_all("gravity_m_s2", &f.gravity_m_s2)?;
        finite_all("base.position_mm", &f.base.position_mm)?;
        finite_all("base.rpy_deg", &f.base.rpy_deg)?;
        finite_all("home_deg", &f.home_deg)?;
        let gravity = Vector3::from(f.gravity_m_s2);
        let world_from_base = Isometry3::from_parts(
            Translation3::from(mm(&f.base.position_mm)),
            rpy(&f.base.rpy_deg),
        );

        let mut mdh = [MdhRow {
            alpha: 0.0,
            a: 0.0,
            d: 0.0,
            offset: 0.0,
        }; N_ACT];
        let mut joint_range = [[0.0; 2]; N_ACT];
        let mut max_speed = [0.0; N_ACT];
        let mut max_acceleration = [None; N_ACT];
        let mut kj = [Matrix3::zeros(); N_ACT];
        let mut dj = [Matrix3::zeros(); N_ACT];
        for (i, j) in f.joints.iter().enumerate() {
            let n = format!("joints[{}]", i + 1);
            finite_all(&n, &[j.alpha_deg, j.a_mm, j.d_mm, j.offset_deg])?;
            finite_all(&format!("{n}.range_deg"), &j.range_deg)?;
            if j.range_deg[0] >= j.range_deg[1] {
                return Err(bad(
                    format!("{n}.range_deg"),
                    format!("{:?}", j.range_deg),
                    "min must be < max",
                ));
            }
            mdh[i] = MdhRow {
                alpha: j.alpha_deg.to_radians(),
                a: j.a_mm * 1e-3,
                d: j.d_mm * 1e-3,
                offset: j.offset_deg.to_radians(),
            };
            joint_range[i] = [j.range_deg[0].to_radians(), j.range_deg[1].to_radians()];
            max_speed[i] =
                positive(&format!("{n}.max_speed_deg_s"), j.max_speed_deg_s)?.to_radians();
            if let Some(a) = j.max_acceleration_deg_s2 {
                max_acceleration[i] =
                    Some(positive(&format!("{n}.max_acceleration_deg_s2"), a)?.to_radians());
            }
            kj[i] = spd3(
                &format!("{n}.stiffness_nm_per_rad"),
                &j.stiffness_nm_per_rad,
                false,
            )?;
            dj[i] = spd3(
                &format!("{n}.damping_nms_per_rad"),
                &j.damping_nms_per_rad,
                true,
            )?;
        }
        let mut link_inertia = [BodyInertia::zero(); N_ACT];
        let mut total_mass = 0.0;
        for (i, l) in f.links.iter().enumerate() {
            let n = format!("links[{}]", i + 1);
            let m = positive(&format!("{n}.mass_kg"), l.mass_kg)?;
            finite_all(&format!("{n}.com_mm"), &l.com_mm)?;
            let ic = inertia_matrix(&format!("{n}.inertia_kg_m2"), &l.inertia_kg_m2)?;
            link_inertia[i] = BodyInertia::from_com(m, mm(&l.com_mm), ic);
            total_mass += m;
        }
        let p = &f.payload;
        if !(p.mass_kg.is_finite() && p.mass_kg >= 0.0) {
            return Err(bad(
                "payload.mass_kg",
                p.mass_kg,
                "must be non-negative and finite",
            ));
        }
        finite_all("payload.com_mm", &p.com_mm)?;
        finite_all("payload.tcp_mm", &p.tcp_mm)?;
        finite_all("payload.tcp_rpy_deg", &p.tcp_rpy_deg)?;
        if p.mass_kg > 0.0 {
            let ic = inertia_matrix("payload.inertia_kg_m2", &p.inertia_kg_m2)?;
            link_inertia[5] =
                link_inertia[5].add(&BodyInertia::from_com(p.mass_kg, mm(&p.com_mm), ic));
            total_mass += p.mass_kg;
        }
        let flange_from_tcp =
            Isometry3::from_parts(Translation3::from(mm(&p.tcp_mm)), rpy(&p.tcp_rpy_deg));
        let home = Vector6::from_iterator(f.home_deg.iter().map(|d| d.to_radians()));

        // Beams: exactly two distinct links (the free-DOF count is fixed at 30).
        if f.beams.len() != 2 {
            return Err(bad(
                "beams",
                f.beams.len(),
                "exactly 2 [[beams]] entries (arm and forearm) are required",
            ));
        }
        if f.beams[0].link == f.beams[1].link {
            return Err(bad(
                "beams.link",
                f.beams[0].link,
                "the two beams must be on different links",
            ));
        }
        let mut beam_of_link: [Option<&BeamFile>; N_ACT] = [None; N_ACT];
        for (bi, b) in f.beams.iter().enumerate() {
            if !(1..=5).contains(&b.link) {
                return Err(bad(
                    format!("beams[{}].link", bi + 1),
                    b.link,
                    "must be 1..5",
                ));
            }
            beam_of_link[b.link - 1] = Some(b);
        }

        let placement_of = |i: usize| -> Placement {
            let r = mdh[i];
            let rx = Matrix3::new(
                1.0,
                0.0,
                0.0,
                0.0,
                r.alpha.cos(),
                -r.alpha.sin(),
                0.0,
                r.alpha.sin(),
                r.alpha.cos(),
            );
            let rz = Matrix3::new(
                r.offset.cos(),
                -r.offset.sin(),
                0.0,
                r.offset.sin(),
                r.offset.cos(),
                0.0,
                0.0,
                0.0,
                1.0,
            );
            Placement {
                rot: rx * rz,
                pos: rx * Vector3::new(r.a, 0.0, r.d),
            }
        };

        let mut chain = Vec::with_capacity(N_CHAIN);
        let mut free_names = Vec::with_capacity(N_FREE);
        let mut stiffness = FreeMatrix::zeros();
        let mut damping = FreeMatrix::zeros();
        let mut next_placement = placement_of(0);
        let mut nfree = 0usize;
        let push_free =
            |chain: &mut Vec<ChainJoint>, nfree: &mut usize, placement, kind, axis, inertia| {
                chain.push(ChainJoint::new(
                    placement,
                    kind,
                    axis,
                    Coordinate::Free(*nfree),
                    inertia,
                ));
                *nfree += 1;
            };
        for i in 0..N_ACT {
            chain.push(ChainJoint::new(
                next_placement,
                JointKind::Revolute,
                Vector3::z(),
                Coordinate::Actuated(i),
                BodyInertia::zero(),
            ));
            let base = nfree;
            push_free(
                &mut chain,
                &mut nfree,
                Placement::identity(),
                JointKind::Revolute,
                Vector3::z(),
                BodyInertia::zero(),
            );
            push_free(
                &mut chain,
                &mut nfree,
                Placement::identity(),
                JointKind::Revolute,
                Vector3::x(),
                BodyInertia::zero(),
            );
            push_free(
                &mut chain,
                &mut nfree,
                Placement::identity(),
                JointKind::Revolute,
                Vector3::y(),
                link_inertia[i],
            );
            for s in ["axial", "tilt x", "tilt y"] {
                free_names.push(format!("J{} {s}", i + 1));
            }
            stiffness
                .fixed_view_mut::<3, 3>(base, base)
                .copy_from(&kj[i]);
            damping.fixed_view_mut::<3, 3>(base, base).copy_from(&dj[i]);
            next_placement = if i + 1 < N_ACT {
                placement_of(i + 1)
            } else {
                Placement::identity()
            };
            if let Some(b) = beam_of_link[i] {
                let n = format!("beams[link {}]", i + 1);
                if i + 1 >= N_ACT {
                    return Err(bad(format!("{n}.link"), i + 1, "no distal joint"));
                }
                let p = next_placement.pos;
                let l = p.norm();
                let lf = positive(&format!("{n}.length_mm"), b.length_mm)? * 1e-3;
                if l < 1e-3 {
                    return Err(bad(
                        format!("{n}.link"),
                        i + 1,
                        "frame i+1 origin coincides with frame i: no beam",
                    ));
                }
                if (lf - l).abs() > 1e-3 {
                    return Err(bad(
                        format!("{n}.length_mm"),
                        b.length_mm,
                        format!(
                            "does not match the kinematics ({:.1} mm between the joint frames)",
                            l * 1e3
                        ),
                    ));
                }
                let e = positive(&format!("{n}.young_gpa"), b.young_gpa)? * 1e9;
                let g = positive(&format!("{n}.shear_gpa"), b.shear_gpa)? * 1e9;
                let a = positive(&format!("{n}.area_mm2"), b.area_mm2)? * 1e-6;
                let iy = positive(&format!("{n}.iy_mm4"), b.iy_mm4)? * 1e-12;
                let iz = positive(&format!("{n}.iz_mm4"), b.iz_mm4)? * 1e-12;
                let jt = positive(&format!("{n}.j_mm4"), b.j_mm4)? * 1e-12;
                if !(b.damping_s.is_finite() && b.damping_s >= 0.0) {
                    return Err(bad(
                        format!("{n}.damping_s"),
                        b.damping_s,
                        "must be non-negative and finite",
                    ));
                }
                let xb = p / l;
                let zc = Vector3::z() - xb * xb.z;
                let zb = if zc.norm() > 1e-6 {
                    zc.normalize()
                } else {
                    (Vector3::y() - xb * xb.y).normalize()
                };
                let yb = zb.cross(&xb);
                let axes = [xb, yb, zb];
                let bname = match i + 1 {
                    2 => "arm".to_string(),
                    3 => "forearm".to_string(),
                    k => format!("link{k} beam"),
                };
                let base = nfree;
                let at_end = Placement {
                    rot: Matrix3::identity(),
                    pos: p,
                };
                for (k, ax) in axes.iter().enumerate() {
                    let pl = if k == 0 {
                        at_end
                    } else {
                        Placement::identity()
                    };
                    push_free(
                        &mut chain,
                        &mut nfree,
                        pl,
                        JointKind::Prismatic,
                        *ax,
                        BodyInertia::zero(),
                    );
                }
                let md = positive(&format!("{n}.distal_mass_kg"), b.distal_mass_kg)?;
                let id = inertia_matrix(
                    &format!("{n}.distal_inertia_kg_m2"),
                    &b.distal_inertia_kg_m2,
                )?;
                total_mass += md;
                let lump = BodyInertia::from_com(md, Vector3::zeros(), id);
                for (k, ax) in axes.iter().enumerate() {
                    let body = if k == 2 { lump } else { BodyInertia::zero() };
                    push_free(
                        &mut chain,
                        &mut nfree,
                        Placement::identity(),
                        JointKind::Revolute,
                        *ax,
                        body,
                    );
                }
                for s in ["ux", "uy", "uz", "rx", "ry", "rz"] {
                    free_names.push(format!("{bname} {s}"));
                }
                let kb = beam_stiffness(l, e, g, a, iy, iz, jt);
                stiffness.fixed_view_mut::<6, 6>(base, base).copy_from(&kb);
                damping
                    .fixed_view_mut::<6, 6>(base, base)
                    .copy_from(&(kb * b.damping_s));
                // The next actuated joint starts at the beam end.
                next_placement.pos = Vector3::zeros();
            }
        }
        debug_assert_eq!(chain.len(), N_CHAIN);
        debug_assert_eq!(nfree, N_FREE);
        let mut free_index = [0usize; N_FREE];
        let mut act_index = [0usize; N_ACT];
        for (c, j) in chain.iter().enumerate() {
            match j.coord {
                Coordinate::Actuated(k) => act_index[k] = c,
                Coordinate::Free(k) => free_index[k] = c,
            }
        }
        let last_from_tcp = Placement {
            rot: flange_from_tcp.rotation.to_rotation_matrix().into_inner(),
            pos: flange_from_tcp.translation.vector,
        };
        Ok(Self {
            name: f.name.clone(),
            gravity,
            world_from_base,
            flange_from_tcp,
            mdh,
            joint_range,
            max_speed,
            max_acceleration,
            home,
            chain,
            last_from_tcp,
            stiffness,
            damping,
            free_names,
            free_index,
            act_index,
            total_mass,
            integrator: f.integrator,
        })
    }

    /// Copy with every stiffness (joints and beams) multiplied by `factor` (damping unchanged).
    pub fn with_stiffness_scaled(&self, factor: f64) -> Self {
        let mut m = self.clone();
        m.stiffness *= factor;
        m
    }

    /// Copy with every damping multiplied by `factor` (0 = undamped).
    pub fn with_damping_scaled(&self, factor: f64) -> Self {
        let mut m = self.clone();
        m.damping *= factor;
        m
    }

    /// Potential energy of the springs ½ xᵀ K x (J).
    pub fn spring_energy(&self, x: &FreeVector) -> f64 {
        0.5 * x.dot(&(self.stiffness * x))
    }
}
