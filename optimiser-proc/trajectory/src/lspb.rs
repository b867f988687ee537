//! Jerk-limited LSPB speed profile in the curvilinear abscissa s (paper section 2.2, Eq. 5): "linear segments
//! with parabolic blends" whose blends are jerk-limited S-curves, so that the acceleration s̈ is continuous and
//! the jerk piecewise constant. Each piece k of the profile integrates Eq. 5 exactly:
//!
//! s = J_k Δt³/6 + s̈_{k−1} Δt²/2 + ṡ_{k−1} Δt + s_{k−1},  ṡ = J_k Δt²/2 + s̈_{k−1} Δt + ṡ_{k−1},
//! s̈ = J_k Δt + s̈_{k−1},  s⃛ = J_k,  Δt = t − t_k.
//!
//! Reference for the S-curve (double-S) blend: Biagiotti & Melchiorri, *Trajectory Planning for Automatic
//! Machines and Robots*, §3.4 (Springer 2008). A blend from speed v0 to v1 (rest acceleration at both ends)
//! with limits a_max, j_max has Δv = |v1 − v0|:
//! - Δv ≥ a_max²/j_max: jerk ±j_max for T_j = a_max/j_max, constant acceleration for T_a = Δv/a_max − T_j,
//!   jerk ∓j_max for T_j;
//! - otherwise a_max is not reached: T_j = √(Δv/j_max), T_a = 0, peak acceleration √(Δv·j_max).
//!
//! Its duration is T = 2T_j + T_a and, the speed being point-symmetric about the blend mid-time, its length
//! in s is D = (v0 + v1) T / 2.
//!
//! Representation. The profile is a sorted list of non-overlapping TRANSITIONS placed in s (each a blend
//! between two speed levels occupying [s_start, s_start + D]) separated by PLATEAUS of constant speed. The base
//! profile goes from rest to the feed at s = 0 and from the feed to rest ending at s = L. If the path is too
//! short for both blends (2·D(0, feed) > L) the plateau is LOWERED to the level v_p with 2·D(0, v_p) = L
//! (closed form), the two blends touching at L/2 with zero acceleration there. A base with several programmed
//! feeds ([`SpeedProfile::from_feed_spans`], one level per run of G-code blocks with the same F) places each
//! feed DECREASE before its boundary and each INCREASE after it, so no block runs above its F.
//!
//! Overlays (the paper's local lspb "applied on the top of the operation speed profile"). An overlay
//! (s_a, s_b, f_k) takes the plateau speed v_c that holds on its section and inserts the blend v_c → f_k and
//! the blend f_k → v_c. With [`BlendPlacement::Inside`] (default) the blends lie inside [s_a, s_b]: the profile
//! outside the section is untouched whatever f_k, which keeps design variables independent in an
//! optimisation; f_k holds on [s_a + D(v_c, f_k), s_b − D(f_k, v_c)]. With [`BlendPlacement::Outside`] f_k
//! holds on all of [s_a, s_b] and the blends extend before s_a and after s_b. An overlay whose occupied
//! interval crosses any existing transition (the start/stop ramps or another overlay's blends) is an
//! [`TrajectoryError::OverlayOverlap`]; an overlay lying entirely on another overlay's level plateau is
//! allowed (nesting: it blends from and back to that level). A section too short for its two blends is
//! [`TrajectoryError::OverlayInfeasible`]. The path is never touched: overlays only change s(t). Replacing or
//! clearing overlays starts again from the BASE transitions (every programmed feed change kept).
//!
//! Integration chains the transitions: each must start at the abscissa and speed reached so far (round-off
//! only); otherwise [`TrajectoryError::ProfileInconsistent`], never a reset of ṡ (a jump in the setpoints).

use serde::{Deserialize, Serialize};

use crate::error::{Result, TrajectoryError};

/// Kinematic limits of the speed profile, along the path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ProfileLimits {
    /// Maximal path speed ṡ (m/s). Default 0.1 m/s (6 m/min; the paper's feed bounds are 0.5–1.5 × 37.5 mm/s).
    pub v_max: f64,
    /// Maximal path acceleration |s̈| (m/s²). Default 1.0 m/s² (estimate: gentle for a heavy milling robot;
    /// 0 → 37.5 mm/s in 0.12 s over 2.3 mm with the default jerk).
    pub a_max: f64,
    /// Maximal path jerk |s⃛| (m/s³). Default 10 m/s³ (estimate; a_max is reached after 0.1 s).
    pub j_max: f64,
}

impl Default for ProfileLimits {
    fn default() -> Self {
        Self {
            v_max: 0.1,
            a_max: 1.0,
            j_max: 10.0,
        }
    }
}

impl ProfileLimits {
    fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("v_max", self.v_max),
            ("a_max", self.a_max),
            ("j_max", self.j_max),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(TrajectoryError::InvalidParameter {
                    name,
                    message: format!("must be finite and > 0, got {v}"),
                });
            }
        }
        Ok(())
    }
}

/// Timing of a jerk-limited blend between two speeds (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Blend {
    t_j: f64,
    t_a: f64,
    duration: f64,
    distance: f64,
}

fn blend(v0: f64, v1: f64, lim: &ProfileLimits) -> Blend {
    let dv = (v1 - v0).abs();
    if dv == 0.0 {
        return Blend {
            t_j: 0.0,
            t_a: 0.0,
            duration: 0.0,
            distance: 0.0,
        };
    }
    let (t_j, t_a) = if dv * lim.j_max >= lim.a_max * lim.a_max {
        (
            lim.a_max / lim.j_max,
            dv / lim.a_max - lim.a_max / lim.j_max,
        )
    } else {
        ((dv / lim.j_max).sqrt(), 0.0)
    };
    let duration = 2.0 * t_j + t_a;
    Blend {
        t_j,
        t_a,
        duration,
        distance: 0.5 * (v0 + v1) * duration,
    }
}

/// Length in s (m) of a jerk-limited blend from `v_from` to `v_to` (m/s) under `limits`.
pub fn blend_distance(v_from: f64, v_to: f64, limits: &ProfileLimits) -> f64 {
    blend(v_from, v_to, limits).distance
}

/// Duration (s) of a jerk-limited blend from `v_from` to `v_to` (m/s) under `limits`.
pub fn blend_duration(v_from: f64, v_to: f64, limits: &ProfileLimits) -> f64 {
    blend(v_from, v_to, limits).duration
}

/// Where the blends of an overlay are placed relative to its section [s_a, s_b].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum BlendPlacement {
    /// Blends inside [s_a, s_b]: nothing outside the section changes (default).
    #[default]
    Inside,
    /// Level held on the whole [s_a, s_b]; blends before s_a and after s_b.
    Outside,
}

/// A local speed level on a section of the path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Overlay {
    /// Section start (m).
    pub s_a: f64,
    /// Section end (m), > s_a.
    pub s_b: f64,
    /// Speed level f_k (m/s), in (0, v_max].
    pub level: f64,
    /// Placement of the blends.
    #[serde(default)]
    pub placement: BlendPlacement,
}

impl Overlay {
    /// Overlay with the blends inside [s_a, s_b].
    pub fn inside(s_a: f64, s_b: f64, level: f64) -> Self {
        Self {
            s_a,
            s_b,
            level,
            placement: BlendPlacement::Inside,
        }
    }

    /// Overlay holding `level` on all of [s_a, s_b], blends outside.
    pub fn outside(s_a: f64, s_b: f64, level: f64) -> Self {
        Self {
            s_a,
            s_b,
            level,
            placement: BlendPlacement::Outside,
        }
    }
}

/// A jerk-limited blend placed in s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    /// Abscissa where the blend starts (m).
    pub s_start: f64,
    /// Abscissa where it ends (m).
    pub s_end: f64,
    /// Speed before (m/s).
    pub v_from: f64,
    /// Speed after (m/s).
    pub v_to: f64,
}

/// One piece of constant jerk (Eq. 5), with its start state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JerkSegment {
    /// Start time t_k (s).
    pub t0: f64,
    /// Duration (s).
    pub duration: f64,
    /// s at t_k (m).
    pub s0: f64,
    /// ṡ at t_k (m/s).
    pub v0: f64,
    /// s̈ at t_k (m/s²).
    pub a0: f64,
    /// Constant jerk J_k (m/s³).
    pub jerk: f64,
}

impl JerkSegment {
    /// State (s, ṡ, s̈, s⃛) at Δt from the segment start, Eq. 5.
    fn state(&self, dt: f64) -> ProfileState {
        let j = self.jerk;
        ProfileState {
            s: j * dt * dt * dt / 6.0 + 0.5 * self.a0 * dt * dt + self.v0 * dt + self.s0,
            s_dot: 0.5 * j * dt * dt + self.a0 * dt + self.v0,
            s_ddot: j * dt + self.a0,
            jerk: j,
        }
    }
}

/// Kinematic state of the profile at one time.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ProfileState {
    /// Abscissa s (m).
    pub s: f64,
    /// Path speed ṡ (m/s).
    pub s_dot: f64,
    /// Path acceleration s̈ (m/s²).
    pub s_ddot: f64,
    /// Path jerk s⃛ (m/s³).
    pub jerk: f64,
}

/// A jerk-limited LSPB speed profile over [0, length] with local overlays.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpeedProfile {
    limits: ProfileLimits,
    length: f64,
    feed: f64,
    plateau: f64,
    base_levels: Vec<(f64, f64)>,
    base_transitions: Vec<Transition>,
    overlays: Vec<Overlay>,
    transitions: Vec<Transition>,
    segments: Vec<JerkSegment>,
    duration: f64,
}

/// Relative tolerance on abscissae when checking contacts between transitions (m).
const S_TOL: f64 = 1e-12;

/// Relative tolerance (of v_max, resp. a_max) on the speed and acceleration where transitions chain.
const V_TOL: f64 = 1e-9;

/// Integrates Eq. 5 piece by piece over `transitions` (sorted, non-overlapping, from rest at s = 0 to rest at
/// s = `length`), constant speed on the plateaus between them; fills `segs` (cleared first) and returns the
/// duration (s). The transitions must CHAIN: each starts at the abscissa and the speed the integration has
/// reached (within round-off). Anything else is a [`TrajectoryError::ProfileInconsistent`]: the speed is never
/// reset to a transition's `v_from`, which would be a jump of ṡ (unbounded s̈) in the setpoints.
fn integrate(
    transitions: &[Transition],
    lim: &ProfileLimits,
    length: f64,
    segs: &mut Vec<JerkSegment>,
) -> Result<f64> {
    let s_tol = S_TOL * length.max(1.0);
    let v_tol = V_TOL * lim.v_max;
    let inconsistent = |message: String| TrajectoryError::ProfileInconsistent { message };
    segs.clear();
    let mut state = ProfileState::default();
    let mut t = 0.0;
    let push =
        |segs: &mut Vec<JerkSegment>, state: &mut ProfileState, t: &mut f64, jerk: f64, d: f64| {
            if d <= 0.0 {
                return;
            }
            let seg = JerkSegment {
                t0: *t,
                duration: d,
                s0: state.s,
                v0: state.s_dot,
                a0: state.s_ddot,
                jerk,
            };
            *state = seg.state(d);
            *t += d;
            segs.push(seg);
        };
    for (k, tr) in transitions.iter().enumerate() {
        if (tr.v_from - state.s_dot).abs() > v_tol {
            return Err(inconsistent(format!(
                "transition {k} ({} → {} m/s on [{:.9e}, {:.9e}] m) starts from {} m/s but the speed there is \
                 {} m/s",
                tr.v_from, tr.v_to, tr.s_start, tr.s_end, tr.v_from, state.s_dot
            )));
        }
        let gap = tr.s_start - state.s;
        if gap < -s_tol || (gap > s_tol && state.s_dot <= 0.0) {
            return Err(inconsistent(format!(
                "transition {k} ({} → {} m/s) starts at s = {:.9e} m, the previous one ends at {:.9e} m at \
                 {} m/s",
                tr.v_from, tr.v_to, tr.s_start, state.s, state.s_dot
            )));
        }
        if gap > 0.0 && state.s_dot > 0.0 {
            let d = gap / state.s_dot;
            push(segs, &mut state, &mut t, 0.0, d);
        }
        let b = blend(tr.v_from, tr.v_to, lim);
        let sign = if tr.v_to > tr.v_from { 1.0 } else { -1.0 };
        // The speed matches within round-off (checked above); take the exact level.
        state.s_dot = tr.v_from;
        push(segs, &mut state, &mut t, sign * lim.j_max, b.t_j);
        push(segs, &mut state, &mut t, 0.0, b.t_a);
        push(segs, &mut state, &mut t, -sign * lim.j_max, b.t_j);
        if (state.s_dot - tr.v_to).abs() > v_tol
            || state.s_ddot.abs() > V_TOL * lim.a_max
            || (state.s - tr.s_end).abs() > s_tol
        {
            return Err(inconsistent(format!(
                "transition {k} ({} → {} m/s on [{:.9e}, {:.9e}] m) integrates to {} m/s, {} m/s² at \
                 s = {:.9e} m",
                tr.v_from, tr.v_to, tr.s_start, tr.s_end, state.s_dot, state.s_ddot, state.s
            )));
        }
        // Snap the end of the blend to its exact level (removes round-off of ~1e-17 m/s).
        state.s_dot = tr.v_to;
        state.s_ddot = 0.0;
    }
    if state.s_dot != 0.0 || (state.s - length).abs() > s_tol {
        return Err(inconsistent(format!(
            "the transitions end at s = {:.9e} m at {} m/s, not at rest at the path length {length} m",
            state.s, state.s_dot
        )));
    }
    Ok(t)
}

impl SpeedProfile {
    /// Rest → `feed` → rest over a path of `length` (m), `feed` in (0, v_max] (m/s). Short paths lower the
    /// plateau (module doc); [`SpeedProfile::plateau`] tells the level reached.
    pub fn new(length: f64, feed: f64, limits: ProfileLimits) -> Result<Self> {
        limits.validate()?;
        if !(length.is_finite() && length > 0.0) {
            return Err(TrajectoryError::InvalidParameter {
                name: "length",
                message: format!("must be finite and > 0 m, got {length}"),
            });
        }
        if !(feed.is_finite() && feed > 0.0 && feed <= limits.v_max) {
            return Err(TrajectoryError::InvalidParameter {
                name: "feed",
                message: format!("must be in (0, v_max = {}] m/s, got {feed}", limits.v_max),
            });
        }
        let d = blend(0.0, feed, &limits).distance;
        let plateau = if 2.0 * d <= length {
            feed
        } else {
            // 2 D(0, v) = L. Without constant-acceleration phase D = v^{3/2} / √j; with it
            // D = v (v/a + a/j) / 2, i.e. v² + v a²/j − a L = 0.
            let (a, j) = (limits.a_max, limits.j_max);
            let v = (0.5 * length * j.sqrt()).powf(2.0 / 3.0);
            if v * j <= a * a {
                v
            } else {
                0.5 * (-a * a / j + (a.powi(4) / (j * j) + 4.0 * a * length).sqrt())
            }
            .min(feed)
        };
        let d = blend(0.0, plateau, &limits).distance;
        let transitions = vec![
            Transition {
                s_start: 0.0,
                s_end: d,
                v_from: 0.0,
                v_to: plateau,
            },
            Transition {
                s_start: (length - d).max(d),
                s_end: length,
                v_from: plateau,
                v_to: 0.0,
            },
        ];
        let mut p = Self {
            limits,
            length,
            feed,
            plateau,
            base_levels: vec![(length, feed)],
            base_transitions: transitions.clone(),
            overlays: Vec::new(),
            transitions,
            segments: Vec::new(),
            duration: 0.0,
        };
        p.rebuild()?;
        Ok(p)
    }

    /// Base profile plus `overlays` applied in order.
    pub fn with_overlays(
        length: f64,
        feed: f64,
        limits: ProfileLimits,
        overlays: &[Overlay],
    ) -> Result<Self> {
        let mut p = Self::new(length, feed, limits)?;
        for o in overlays {
            p.add_overlay(*o)?;
        }
        Ok(p)
    }

    /// Base profile with several programmed feed levels (e.g. a plunge at a lower F, one level per G-code
    /// block run): `spans[k] = (s_end_k, feed_k)`, feed_k holding up to s_end_k, s_end increasing, the last one
    /// equal to `length` (m). CNC-like placement of each feed change: a DECREASE is completed before the
    /// boundary (blend on [s_end_k − D, s_end_k]), an INCREASE starts at it (blend on [s_end_k, s_end_k + D]), so
    /// a block never runs faster than its programmed feed. Start from rest inside the first span, stop at rest
    /// at `length`. Spans too short for their blends are an error (no plateau lowering with several levels; a
    /// single span behaves as [`SpeedProfile::new`]).
    pub fn from_feed_spans(
        length: f64,
        spans: &[(f64, f64)],
        limits: ProfileLimits,
    ) -> Result<Self> {
        limits.validate()?;
        let bad = |message: String| TrajectoryError::InvalidParameter {
            name: "feed_spans",
            message,
        };
        let mut merged: Vec<(f64, f64)> = Vec::with_capacity(spans.len());
        let mut prev_end = 0.0;
        for (k, &(s_end, f)) in spans.iter().enumerate() {
            if !(s_end.is_finite() && s_end > prev_end) {
                return Err(bad(format!(
                    "span {k}: end {s_end} m not after {prev_end} m"
                )));
            }
            if !(f.is_finite() && f > 0.0 && f <= limits.v_max) {
                return Err(bad(format!(
                    "span {k}: feed {f} m/s not in (0, v_max = {}]",
                    limits.v_max
                )));
            }
            prev_end = s_end;
            match merged.last_mut() {
                Some(last) if last.1 == f => last.0 = s_end,
                _ => merged.push((s_end, f)),
            }
        }
        let Some(&(last_end, _)) = merged.last() else {
            return Err(bad("no span".into()));
        };
        if (last_end - length).abs() > 1e-9 * length.max(1.0) {
            return Err(bad(format!(
                "spans end at {last_end} m, the path is {length} m long"
            )));
        }
        if merged.len() == 1 {
            return Self::new(length, merged[0].1, limits);
        }
        if let Some(last) = merged.last_mut() {
            last.0 = length;
        }
        let mut transitions = Vec::with_capacity(merged.len() + 1);
        let f0 = merged[0].1;
        transitions.push(Transition {
            s_start: 0.0,
            s_end: blend_distance(0.0, f0, &limits),
            v_from: 0.0,
            v_to: f0,
        });
        for w in merged.windows(2) {
            let ((b, fa), (_, fb)) = (w[0], w[1]);
            let d = blend_distance(fa, fb, &limits);
            let (s0, s1) = if fb < fa { (b - d, b) } else { (b, b + d) };
            transitions.push(Transition {
                s_start: s0,
                s_end: s1,
                v_from: fa,
                v_to: fb,
            });
        }
        let fl = merged[merged.len() - 1].1;
        let d = blend_distance(fl, 0.0, &limits);
        transitions.push(Transition {
            s_start: length - d,
            s_end: length,
            v_from: fl,
            v_to: 0.0,
        });
        for w in transitions.windows(2) {
            if w[1].s_start < w[0].s_end - S_TOL || w[1].s_start < -S_TOL {
                return Err(bad(format!(
                    "the feed change {} → {} m/s on [{:.6e}, {:.6e}] m overlaps the one {} → {} m/s on \
                     [{:.6e}, {:.6e}] m: span too short for its blends",
                    w[1].v_from, w[1].v_to, w[1].s_start, w[1].s_end, w[0].v_from, w[0].v_to, w[0].s_start, w[0].s_end
                )));
            }
        }
        let top = merged.iter().map(|m| m.1).fold(0.0, f64::max);
        let mut p = Self {
            limits,
            length,
            feed: top,
            plateau: top,
            base_levels: merged,
            base_transitions: transitions.clone(),
            overlays: Vec::new(),
            transitions,
            segments: Vec::new(),
            duration: 0.0,
        };
        p.rebuild()?;
        Ok(p)
    }

    /// The same profile with the overlay levels replaced by `levels` (same sections, same order): the call of
    /// a feedrate optimisation whose design variables are the overlay levels.
    pub fn with_overlay_levels(&self, levels: &[f64]) -> Result<Self> {
        if levels.len() != self.overlays.len() {
            return Err(TrajectoryError::InvalidParameter {
                name: "levels",
                message: format!(
                    "{} levels for {} overlays",
                    levels.len(),
                    self.overlays.len()
                ),
            });
        }
        let overlays: Vec<Overlay> = self
            .overlays
            .iter()
            .zip(levels)
            .map(|(o, &level)| Overlay { level, ..*o })
            .collect();
        self.with_replaced_overlays(&overlays)
    }

    /// The same base profile (every programmed feed change, limits) with `overlays` instead of the current
    /// ones; `&[]` gives the base profile exactly.
    pub fn with_replaced_overlays(&self, overlays: &[Overlay]) -> Result<Self> {
        let mut p = self.clone();
        p.clear_overlays()?;
        for o in overlays {
            p.add_overlay(*o)?;
        }
        Ok(p)
    }

    /// Adds an overlay (module doc). On error the profile is unchanged.
    pub fn add_overlay(&mut self, overlay: Overlay) -> Result<()> {
        let Overlay {
            s_a,
            s_b,
            level,
            placement,
        } = overlay;
        let infeasible = |message: String| TrajectoryError::OverlayInfeasible {
            s_a,
            s_b,
            level,
            message,
        };
        if !(s_a.is_finite() && s_b.is_finite() && s_a < s_b) {
            return Err(infeasible("the section needs finite s_a < s_b".into()));
        }
        if s_a < 0.0 || s_b > self.length {
            return Err(infeasible(format!(
                "the section leaves the path [0, {} m]",
                self.length
            )));
        }
        if !(level.is_finite() && level > 0.0 && level <= self.limits.v_max) {
            return Err(infeasible(format!(
                "the level must be in (0, v_max = {}] m/s",
                self.limits.v_max
            )));
        }
        // Plateau speed at s_a: the level after the last transition starting at or before s_a.
        let v_c = self.plateau_speed_at(s_a);
        let d_in = blend(v_c, level, &self.limits).distance;
        let d_out = blend(level, v_c, &self.limits).distance;
        let (s0, s1) = match placement {
            BlendPlacement::Inside => (s_a, s_b),
            BlendPlacement::Outside => (s_a - d_in, s_b + d_out),
        };
        if let Some(t) = self
            .transitions
            .iter()
            .find(|t| t.s_start < s1 - S_TOL && t.s_end > s0 + S_TOL)
        {
            return Err(TrajectoryError::OverlayOverlap {
                s_a,
                s_b,
                other_start: t.s_start,
                other_end: t.s_end,
            });
        }
        if d_in + d_out > (s1 - s0) * (1.0 + 1e-12) {
            return Err(infeasible(format!(
                "the blends {v_c} → {level} → {v_c} m/s need {:.6e} m, the section has {:.6e} m",
                d_in + d_out,
                s1 - s0
            )));
        }
        let mut transitions = self.transitions.clone();
        if level != v_c {
            let a = Transition {
                s_start: s0,
                s_end: s0 + d_in,
                v_from: v_c,
                v_to: level,
            };
            let b = Transition {
                s_start: s1 - d_out,
                s_end: s1,
                v_from: level,
                v_to: v_c,
            };
            let k = transitions.partition_point(|t| t.s_start <= s0);
            transitions.insert(k, b);
            transitions.insert(k, a);
        }
        let mut segments = Vec::with_capacity(4 * transitions.len());
        let duration = integrate(&transitions, &self.limits, self.length, &mut segments)?;
        self.transitions = transitions;
        self.segments = segments;
        self.duration = duration;
        self.overlays.push(overlay);
        Ok(())
    }

    /// Speed on the plateau at abscissa s (m/s): the level after the last transition starting at or before s
    /// (the "current speed" an overlay at s blends from; meaningful between transitions).
    pub fn plateau_speed_at(&self, s: f64) -> f64 {
        self.transitions
            .iter()
            .take_while(|t| t.s_start <= s + S_TOL)
            .last()
            .map_or(0.0, |t| t.v_to)
    }

    /// The level closest to `target` (m/s) that an INSIDE overlay on [s_a, s_b] can reach: `target` itself when
    /// the section is long enough for both blends, otherwise the level between the current plateau speed and
    /// `target` whose two blends exactly fill the section (bisection, 1e-12 relative). Lets an optimiser clamp
    /// its design variables instead of hitting [`TrajectoryError::OverlayInfeasible`].
    pub fn feasible_level(&self, s_a: f64, s_b: f64, target: f64) -> f64 {
        let v_c = self.plateau_speed_at(s_a);
        let len = s_b - s_a;
        let need =
            |f: f64| blend_distance(v_c, f, &self.limits) + blend_distance(f, v_c, &self.limits);
        if len.is_nan() || len <= 0.0 {
            return v_c;
        }
        if need(target) <= len {
            return target;
        }
        let (mut near, mut far) = (v_c, target);
        for _ in 0..200 {
            let mid = 0.5 * (near + far);
            if need(mid) <= len {
                near = mid;
            } else {
                far = mid;
            }
            if (far - near).abs() <= 1e-12 * target.abs().max(v_c) {
                break;
            }
        }
        near
    }

    /// Removes every overlay: the transitions become the base ones again (start/stop ramps AND every
    /// programmed feed change of [`SpeedProfile::from_feed_spans`]), so the profile equals the freshly built
    /// base. Err only on an internal inconsistency ([`TrajectoryError::ProfileInconsistent`]), never for a
    /// profile built by this crate's constructors.
    pub fn clear_overlays(&mut self) -> Result<()> {
        let mut segments = Vec::with_capacity(4 * self.base_transitions.len());
        let duration = integrate(
            &self.base_transitions,
            &self.limits,
            self.length,
            &mut segments,
        )?;
        self.transitions.clone_from(&self.base_transitions);
        self.segments = segments;
        self.duration = duration;
        self.overlays.clear();
        Ok(())
    }

    /// Integrates Eq. 5 from the current transitions into the segments and the duration.
    fn rebuild(&mut self) -> Result<()> {
        let mut segments = Vec::with_capacity(4 * self.transitions.len());
        self.duration = integrate(&self.transitions, &self.limits, self.length, &mut segments)?;
        self.segments = segments;
        Ok(())
    }

    /// Limits of the profile.
    pub fn limits(&self) -> &ProfileLimits {
        &self.limits
    }

    /// Path length covered (m).
    pub fn length(&self) -> f64 {
        self.length
    }

    /// Requested base feed (m/s); the highest level for [`SpeedProfile::from_feed_spans`].
    pub fn feed(&self) -> f64 {
        self.feed
    }

    /// Base feed levels `(s_end, feed)` (m, m/s) after merging equal neighbours.
    pub fn base_levels(&self) -> &[(f64, f64)] {
        &self.base_levels
    }

    /// Base plateau actually reached (m/s): the feed, or lower on a short path.
    pub fn plateau(&self) -> f64 {
        self.plateau
    }

    /// Overlays in insertion order.
    pub fn overlays(&self) -> &[Overlay] {
        &self.overlays
    }

    /// Transitions (blends) sorted by s.
    pub fn transitions(&self) -> &[Transition] {
        &self.transitions
    }

    /// Constant-jerk pieces of Eq. 5, in time order.
    pub fn segments(&self) -> &[JerkSegment] {
        &self.segments
    }

    /// Total duration (s).
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// State at time t (s): Eq. 5 on the piece containing t; at rest at s = 0 before 0 and at s = length
    /// after the end.
    pub fn eval(&self, t: f64) -> ProfileState {
        if t <= 0.0 || self.segments.is_empty() {
            return ProfileState::default();
        }
        if t >= self.duration {
            return ProfileState {
                s: self.length,
                ..ProfileState::default()
            };
        }
        let k = self
            .segments
            .partition_point(|g| g.t0 <= t)
            .saturating_sub(1);
        let seg = &self.segments[k];
        seg.state(t - seg.t0)
    }

    /// Time (s) at which the profile reaches abscissa s (clamped to [0, length]): inverse of `eval(t).s`.
    pub fn time_at(&self, s: f64) -> f64 {
        if s <= 0.0 || self.segments.is_empty() {
            return 0.0;
        }
        if s >= self.length {
            return self.duration;
        }
        let k = self
            .segments
            .partition_point(|g| g.s0 <= s)
            .saturating_sub(1);
        let seg = &self.segments[k];
        let (mut lo, mut hi) = (0.0, seg.duration);
        let mut tau = if seg.v0 > 0.0 {
            ((s - seg.s0) / seg.v0).min(hi)
        } else {
            0.5 * hi
        };
        for _ in 0..100 {
            let st = seg.state(tau);
            let f = st.s - s;
            if f.abs() <= 1e-15 * self.length.max(1.0) {
                break;
            }
            if f > 0.0 {
                hi = tau;
            } else {
                lo = tau;
            }
            let mut next = if st.s_dot > 0.0 {
                tau - f / st.s_dot
            } else {
                f64::NAN
            };
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            if next == tau {
                break;
            }
            tau = next;
        }
        seg.t0 + tau
    }

    /// Path speed ṡ (m/s) when the profile passes abscissa s.
    pub fn speed_at(&self, s: f64) -> f64 {
        self.eval(self.time_at(s)).s_dot
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(s_start: f64, v_from: f64, v_to: f64, lim: &ProfileLimits) -> Transition {
        Transition {
            s_start,
            s_end: s_start + blend_distance(v_from, v_to, lim),
            v_from,
            v_to,
        }
    }

    /// Transitions that do not chain are reported, never integrated with a reset (jump) of the speed.
    #[test]
    fn integrate_rejects_transitions_that_do_not_chain() {
        let lim = ProfileLimits::default();
        let (len, v1, v2) = (0.15, 0.010, 0.0375);
        let up = ramp(0.0, 0.0, v1, &lim);
        let stop_from = |v: f64| ramp(len - blend_distance(v, 0.0, &lim), v, 0.0, &lim);
        let mut segs = Vec::new();
        // Consistent chain: rest → v1 → v2 → rest.
        let good = [up, ramp(0.05, v1, v2, &lim), stop_from(v2)];
        let t = integrate(&good, &lim, len, &mut segs).unwrap();
        assert!(t > 0.0 && !segs.is_empty());
        // The bug pattern: the feed change v1 → v2 dropped, the stop still starting from v2.
        let skipped = [up, stop_from(v2)];
        match integrate(&skipped, &lim, len, &mut segs) {
            Err(TrajectoryError::ProfileInconsistent { message }) => {
                assert!(message.contains("transition 1"), "{message}")
            }
            other => panic!("expected an inconsistency, got {other:?}"),
        }
        // Overlapping transitions, a gap at rest, not ending at the path length.
        let overlapping = [up, ramp(0.5 * up.s_end, v1, v2, &lim), stop_from(v2)];
        assert!(integrate(&overlapping, &lim, len, &mut segs).is_err());
        let at_rest = [ramp(0.01, 0.0, v2, &lim), stop_from(v2)];
        assert!(integrate(&at_rest, &lim, len, &mut segs).is_err());
        assert!(integrate(&good, &lim, 0.9 * len, &mut segs).is_err());
        assert!(integrate(&[], &lim, len, &mut segs).is_err());
    }
}
