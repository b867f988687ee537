//! Pins the jerk-limited LSPB profile (Eq. 5): blend times and distances against the closed-form double-S
//! formulas, v/a/j limits and acceleration continuity on densely sampled states, monotone s reaching the path
//! length at rest, the lowered plateau of short paths, time_at ∘ eval = identity, and overlays (inside and
//! outside placement) that change the speed only on their section, plus the overlap / infeasibility errors;
//! on a base with several programmed feeds, replacing / clearing overlays keeps every feed change (the speed
//! outside the overlays is the base one, clearing restores the base bit for bit, limits hold).

use trajectory::{
    blend_distance, blend_duration, Overlay, ProfileLimits, SpeedProfile, TrajectoryError,
};

const FEED: f64 = 0.0375;

fn limits() -> ProfileLimits {
    ProfileLimits::default()
}

/// Samples the profile at step dt and checks limits, continuity and Eq. 5 consistency.
fn check_kinematics(p: &SpeedProfile, dt: f64) -> (f64, f64, f64) {
    let lim = *p.limits();
    let n = (p.duration() / dt).ceil() as usize + 1;
    let states: Vec<_> = (0..=n).map(|k| p.eval(k as f64 * dt)).collect();
    let (mut vmax, mut amax, mut jmax): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for w in states.windows(2) {
        let (a, b) = (w[0], w[1]);
        assert!(b.s >= a.s - 1e-15, "s decreases");
        assert!(a.s_dot >= -1e-15);
        vmax = vmax.max(a.s_dot);
        amax = amax.max(a.s_ddot.abs());
        jmax = jmax.max(a.jerk.abs());
        // Continuous acceleration with bounded jerk: |Δs̈| ≤ j_max·dt.
        assert!((b.s_ddot - a.s_ddot).abs() <= lim.j_max * dt * (1.0 + 1e-9) + 1e-15);
        // Speed is the integral of the acceleration (trapezoid, error ≤ j_max dt² / 4 per step).
        let trap = 0.5 * (a.s_ddot + b.s_ddot) * dt;
        assert!((b.s_dot - a.s_dot - trap).abs() <= lim.j_max * dt * dt * 0.26 + 1e-15);
    }
    assert!(vmax <= lim.v_max * (1.0 + 1e-12));
    assert!(amax <= lim.a_max * (1.0 + 1e-12), "a = {amax}");
    assert!(jmax <= lim.j_max * (1.0 + 1e-12));
    let last = states.last().unwrap();
    assert_eq!(last.s, p.length());
    assert_eq!(last.s_dot, 0.0);
    (vmax, amax, jmax)
}

#[test]
fn blend_closed_forms() {
    let lim = limits();
    // Δv = 37.5 mm/s < a²/j = 0.1 m/s: T_j = √(Δv/j), T = 2 T_j, D = (v0+v1) T / 2.
    let tj = (FEED / 10.0f64).sqrt();
    assert!((blend_duration(0.0, FEED, &lim) - 2.0 * tj).abs() < 1e-15);
    assert!((blend_distance(0.0, FEED, &lim) - FEED * tj).abs() < 1e-15);
    // Δv = 0.1, a = 0.2, j = 2: a² / j = 0.02 < Δv → T_j = 0.1, T_a = 0.4, T = 0.6, D = 0.15·0.6 = 0.09.
    let lim2 = ProfileLimits {
        v_max: 0.5,
        a_max: 0.2,
        j_max: 2.0,
    };
    assert!((blend_duration(0.1, 0.2, &lim2) - 0.6).abs() < 1e-15);
    assert!((blend_distance(0.2, 0.1, &lim2) - 0.09).abs() < 1e-15);
}

#[test]
fn base_profile_matches_closed_form_and_limits() {
    let len = 0.15;
    let p = SpeedProfile::new(len, FEED, limits()).unwrap();
    assert_eq!(p.plateau(), FEED);
    let tb = blend_duration(0.0, FEED, &limits());
    let d = blend_distance(0.0, FEED, &limits());
    let expected = 2.0 * tb + (len - 2.0 * d) / FEED;
    assert!(
        (p.duration() - expected).abs() < 1e-12,
        "{} vs {expected}",
        p.duration()
    );
    let (v, a, j) = check_kinematics(&p, 1e-4);
    assert!((v - FEED).abs() < 1e-12);
    // Peak acceleration √(Δv·j) of a blend without constant-acceleration phase.
    assert!(
        (a - (FEED * 10.0f64).sqrt()).abs() < 10.0 * 1e-4 + 1e-9,
        "a = {a}"
    );
    assert_eq!(j, 10.0);
    // Mid-cruise state.
    let mid = p.eval(0.5 * p.duration());
    assert!((mid.s - 0.5 * len).abs() < 1e-12);
    assert_eq!(mid.s_dot, FEED);
    assert_eq!(mid.s_ddot, 0.0);
    // Piece structure: 3 jerk pieces per blend + plateau.
    assert_eq!(p.segments().len(), 5);
}

#[test]
fn blends_reaching_a_max_respect_it() {
    let lim = ProfileLimits {
        v_max: 0.3,
        a_max: 0.2,
        j_max: 2.0,
    };
    let p = SpeedProfile::new(0.5, 0.25, lim).unwrap();
    let (v, a, _) = check_kinematics(&p, 1e-3);
    assert!((v - 0.25).abs() < 1e-12);
    assert!((a - 0.2).abs() < 1e-12, "a = {a}");
    assert_eq!(p.segments().len(), 7);
}

#[test]
fn short_path_lowers_the_plateau() {
    // Without constant acceleration: 2 v^{3/2}/√j = L.
    let len = 3e-3;
    assert!(2.0 * blend_distance(0.0, FEED, &limits()) > len);
    let p = SpeedProfile::new(len, FEED, limits()).unwrap();
    let vp = (0.5 * len * 10f64.sqrt()).powf(2.0 / 3.0);
    assert!((p.plateau() - vp).abs() < 1e-15);
    assert!((2.0 * blend_distance(0.0, p.plateau(), &limits()) - len).abs() < 1e-15);
    let (v, _, _) = check_kinematics(&p, 1e-5);
    assert!(v <= vp * (1.0 + 1e-12) && v > 0.999 * vp);
    // With constant acceleration phase.
    let lim = ProfileLimits {
        v_max: 1.0,
        a_max: 0.2,
        j_max: 2.0,
    };
    let p = SpeedProfile::new(0.2, 0.9, lim).unwrap();
    assert!(p.plateau() < 0.9);
    assert!((2.0 * blend_distance(0.0, p.plateau(), &lim) - 0.2).abs() < 1e-14);
    check_kinematics(&p, 1e-3);
}

#[test]
fn time_at_inverts_eval() {
    let mut p = SpeedProfile::new(0.15, FEED, limits()).unwrap();
    p.add_overlay(Overlay::inside(0.02, 0.04, 0.7 * FEED))
        .unwrap();
    for k in 0..=1000 {
        let s = 0.15 * k as f64 / 1000.0;
        let t = p.time_at(s);
        assert!((p.eval(t).s - s).abs() < 1e-13, "s = {s}");
    }
    for k in 1..1000 {
        let t = p.duration() * k as f64 / 1000.0;
        let s = p.eval(t).s;
        assert!((p.time_at(s) - t).abs() < 1e-9, "t = {t}");
    }
    assert_eq!(p.time_at(0.0), 0.0);
    assert_eq!(p.time_at(0.15), p.duration());
}

#[test]
fn inside_overlay_changes_only_its_section() {
    let len = 0.15;
    let base = SpeedProfile::new(len, FEED, limits()).unwrap();
    let (sa, sb, f) = (0.05, 0.08, 0.5 * FEED);
    let mut p = base.clone();
    p.add_overlay(Overlay::inside(sa, sb, f)).unwrap();
    let d = blend_distance(FEED, f, &limits());
    for k in 0..=3000 {
        let s = len * k as f64 / 3000.0;
        let (v0, v1) = (base.speed_at(s), p.speed_at(s));
        if s <= sa || s >= sb {
            assert!(
                (v1 - v0).abs() < 1e-9,
                "outside the section at s = {s}: {v0} vs {v1}"
            );
        } else if s >= sa + d && s <= sb - d {
            assert!((v1 - f).abs() < 1e-9, "level at s = {s}: {v1}");
        } else {
            assert!(v1 > f - 1e-12 && v1 < FEED + 1e-12);
        }
    }
    // Extra time: the section is run at the overlay speed instead of the feed.
    let tb = blend_duration(FEED, f, &limits());
    let extra = 2.0 * tb + (sb - sa - 2.0 * d) / f - (sb - sa) / FEED;
    assert!((p.duration() - base.duration() - extra).abs() < 1e-12);
    check_kinematics(&p, 1e-4);
}

#[test]
fn outside_overlay_holds_the_level_on_the_section() {
    let base = SpeedProfile::new(0.15, FEED, limits()).unwrap();
    let (sa, sb, f) = (0.05, 0.06, 1.4 * FEED);
    let mut p = base.clone();
    p.add_overlay(Overlay::outside(sa, sb, f)).unwrap();
    let d = blend_distance(FEED, f, &limits());
    for k in 0..=3000 {
        let s = 0.15 * k as f64 / 3000.0;
        let v = p.speed_at(s);
        if (sa..=sb).contains(&s) {
            assert!((v - f).abs() < 1e-9, "s = {s}: {v}");
        } else if s <= sa - d || s >= sb + d {
            assert!((v - base.speed_at(s)).abs() < 1e-9);
        }
    }
    check_kinematics(&p, 1e-4);
}

#[test]
fn several_and_nested_overlays_and_level_updates() {
    let mut p = SpeedProfile::new(0.15, FEED, limits()).unwrap();
    p.add_overlay(Overlay::inside(0.01, 0.03, 0.6 * FEED))
        .unwrap();
    p.add_overlay(Overlay::inside(0.03, 0.05, 1.3 * FEED))
        .unwrap(); // touching: allowed
    p.add_overlay(Overlay::inside(0.09, 0.14, 0.8 * FEED))
        .unwrap();
    // Nested on the level plateau of the last one.
    p.add_overlay(Overlay::inside(0.105, 0.125, 0.5 * FEED))
        .unwrap();
    assert_eq!(p.overlays().len(), 4);
    assert!((p.speed_at(0.115) - 0.5 * FEED).abs() < 1e-12);
    assert!((p.speed_at(0.1) - 0.8 * FEED).abs() < 1e-12);
    check_kinematics(&p, 1e-4);
    // New levels, same sections.
    let q = p
        .with_overlay_levels(&[0.9 * FEED, 1.1 * FEED, 0.7 * FEED, 0.6 * FEED])
        .unwrap();
    assert!((q.speed_at(0.02) - 0.9 * FEED).abs() < 1e-12);
    assert!((q.speed_at(0.115) - 0.6 * FEED).abs() < 1e-12);
    assert!(p.with_overlay_levels(&[FEED]).is_err());
    let mut r = q.clone();
    r.clear_overlays().unwrap();
    assert_eq!(r, SpeedProfile::new(0.15, FEED, limits()).unwrap());
}

#[test]
fn overlapping_or_infeasible_overlays_are_errors_and_leave_the_profile_unchanged() {
    let mut p = SpeedProfile::new(0.15, FEED, limits()).unwrap();
    p.add_overlay(Overlay::inside(0.05, 0.08, 0.5 * FEED))
        .unwrap();
    let before = p.clone();
    // Partial overlap with the existing overlay's exit blend.
    match p.add_overlay(Overlay::inside(0.07, 0.10, 0.9 * FEED)) {
        Err(TrajectoryError::OverlayOverlap { other_end, .. }) => {
            assert!((other_end - 0.08).abs() < 1e-12)
        }
        other => panic!("expected overlap, got {other:?}"),
    }
    // Overlap with the start ramp (first 2.3 mm).
    assert!(matches!(
        p.add_overlay(Overlay::inside(0.001, 0.02, 0.9 * FEED)),
        Err(TrajectoryError::OverlayOverlap { .. })
    ));
    // Too short for the two blends: 2 × D(37.5 → 18.75 mm/s) ≈ 3.9 mm > 2 mm.
    match p.add_overlay(Overlay::inside(0.10, 0.102, 0.5 * FEED)) {
        Err(TrajectoryError::OverlayInfeasible { message, .. }) => {
            assert!(message.contains("need"), "{message}")
        }
        other => panic!("expected infeasible, got {other:?}"),
    }
    // Level above v_max, empty section, outside the path.
    assert!(matches!(
        p.add_overlay(Overlay::inside(0.10, 0.12, 0.2)),
        Err(TrajectoryError::OverlayInfeasible { .. })
    ));
    assert!(p.add_overlay(Overlay::inside(0.12, 0.10, FEED)).is_err());
    assert!(p.add_overlay(Overlay::inside(0.10, 0.16, FEED)).is_err());
    assert_eq!(p, before);
}

#[test]
fn invalid_base_parameters() {
    assert!(SpeedProfile::new(0.15, 0.2, limits()).is_err());
    assert!(SpeedProfile::new(-1.0, FEED, limits()).is_err());
    let bad = ProfileLimits {
        j_max: 0.0,
        ..limits()
    };
    assert!(matches!(
        SpeedProfile::new(0.15, FEED, bad),
        Err(TrajectoryError::InvalidParameter { name: "j_max", .. })
    ));
}

#[test]
fn programmed_feed_levels_never_exceed_the_block_feed() {
    let lim = limits();
    // 37.5 mm/s up to 0.05 m, then 20 mm/s up to 0.1 m, then 30 mm/s to 0.15 m.
    let spans = [(0.05, FEED), (0.08, 0.020), (0.10, 0.020), (0.15, 0.030)];
    let p = SpeedProfile::from_feed_spans(0.15, &spans, lim).unwrap();
    assert_eq!(
        p.base_levels(),
        &[(0.05, FEED), (0.10, 0.020), (0.15, 0.030)]
    );
    let d_down = blend_distance(FEED, 0.020, &lim);
    let d_up = blend_distance(0.020, 0.030, &lim);
    for k in 0..=3000 {
        let s = 0.15 * k as f64 / 3000.0;
        let v = p.speed_at(s);
        let cap = if s <= 0.05 {
            FEED
        } else if s <= 0.10 {
            0.020
        } else {
            0.030
        };
        assert!(v <= cap + 1e-12, "s = {s}: {v} > {cap}");
        if s > 0.05 + 1e-9 && s < 0.10 - 1e-9 {
            assert!((v - 0.020).abs() < 1e-9, "s = {s}: {v}");
        }
        if s > 0.10 + d_up + 1e-9 && s < 0.15 - blend_distance(0.030, 0.0, &lim) - 1e-9 {
            assert!((v - 0.030).abs() < 1e-9, "s = {s}: {v}");
        }
    }
    assert!((p.speed_at(0.05 - d_down) - FEED).abs() < 1e-9);
    check_kinematics(&p, 1e-4);
    // Overlays compose with the levels and survive level updates.
    let mut q = p.clone();
    q.add_overlay(Overlay::inside(0.06, 0.09, 0.010)).unwrap();
    let r = q.with_overlay_levels(&[0.015]).unwrap();
    assert_eq!(r.base_levels(), p.base_levels());
    assert!((r.speed_at(0.075) - 0.015).abs() < 1e-12);
    // A short span at a LOWER feed is always feasible (blends outside it); a short span at a HIGHER feed,
    // too short for its two blends, is rejected.
    let dip = [(0.05, FEED), (0.0505, 0.010), (0.15, FEED)];
    let p = SpeedProfile::from_feed_spans(0.15, &dip, lim).unwrap();
    assert!((p.speed_at(0.05025) - 0.010).abs() < 1e-12);
    let short = [(0.05, 0.010), (0.0505, FEED), (0.15, 0.010)];
    assert!(matches!(
        SpeedProfile::from_feed_spans(0.15, &short, lim),
        Err(TrajectoryError::InvalidParameter {
            name: "feed_spans",
            ..
        })
    ));
    // Spans must end at the path length.
    assert!(SpeedProfile::from_feed_spans(0.15, &[(0.1, FEED)], lim).is_err());
    // A single level is the plain profile.
    assert_eq!(
        SpeedProfile::from_feed_spans(0.15, &[(0.07, FEED), (0.15, FEED)], lim).unwrap(),
        SpeedProfile::new(0.15, FEED, lim).unwrap()
    );
}

#[test]
fn feasible_level_clamps_short_sections() {
    let mut p = SpeedProfile::new(0.15, FEED, limits()).unwrap();
    // 10 mm is enough for 37.5 → 18.75 → 37.5 mm/s (≈ 4.9 mm of blends).
    assert_eq!(p.feasible_level(0.05, 0.06, 0.5 * FEED), 0.5 * FEED);
    // 2 mm is not: the clamped level's blends fill the section exactly and the overlay is accepted.
    let f = p.feasible_level(0.10, 0.102, 0.5 * FEED);
    assert!(f > 0.5 * FEED && f < FEED, "{f}");
    let need = 2.0 * blend_distance(FEED, f, &limits());
    assert!((need - 0.002).abs() < 1e-12, "{need}");
    p.add_overlay(Overlay::inside(0.10, 0.102, f)).unwrap();
    assert!((p.speed_at(0.101) - f).abs() < 1e-9);
    assert_eq!(p.plateau_speed_at(0.08), FEED);
}

/// Multi-feed base: rest → 10 mm/s (plunge-like) → 37.5 mm/s → 20 mm/s → rest over 0.15 m (4 transitions).
fn multi_feed_base() -> SpeedProfile {
    let spans = [(0.02, 0.010), (0.09, FEED), (0.15, 0.020)];
    let p = SpeedProfile::from_feed_spans(0.15, &spans, limits()).unwrap();
    assert_eq!(p.transitions().len(), 4);
    p
}

/// The overlays of the multi-feed tests, on the 37.5 mm/s and the 20 mm/s plateaus.
fn multi_feed_overlays(l1: f64, l2: f64) -> [Overlay; 2] {
    [
        Overlay::inside(0.03, 0.06, l1),
        Overlay::inside(0.10, 0.13, l2),
    ]
}

/// Speed of `p` equals the base's outside the sections, and the levels hold inside them (away from blends).
fn assert_local_to_sections(p: &SpeedProfile, base: &SpeedProfile, overlays: &[Overlay]) {
    let lim = limits();
    for k in 0..=3000 {
        let s = 0.15 * k as f64 / 3000.0;
        let (vb, v) = (base.speed_at(s), p.speed_at(s));
        match overlays.iter().find(|o| s > o.s_a && s < o.s_b) {
            None => assert!(
                (v - vb).abs() < 1e-9,
                "outside the overlays at s = {s}: {v} m/s, base {vb} m/s"
            ),
            Some(o) => {
                let v_c = base.plateau_speed_at(o.s_a);
                let d = blend_distance(v_c, o.level, &lim);
                if s >= o.s_a + d && s <= o.s_b - d {
                    assert!((v - o.level).abs() < 1e-9, "level at s = {s}: {v}");
                }
                assert!(v <= v_c.max(o.level) + 1e-12 && v >= v_c.min(o.level) - 1e-12);
            }
        }
    }
}

#[test]
fn replacing_overlays_on_several_feed_levels_keeps_the_base_feed_changes() {
    let base = multi_feed_base();
    check_kinematics(&base, 1e-4);
    let mut p = base.clone();
    for o in multi_feed_overlays(0.6 * FEED, 0.7 * 0.020) {
        p.add_overlay(o).unwrap();
    }
    assert_local_to_sections(&p, &base, &multi_feed_overlays(0.6 * FEED, 0.7 * 0.020));
    check_kinematics(&p, 1e-4);
    // New levels (the feedrate optimiser's call), including levels above the base plateau.
    let (l1, l2) = (1.2 * FEED, 1.4 * 0.020);
    let q = p.with_overlay_levels(&[l1, l2]).unwrap();
    assert_eq!(q.transitions().len(), 8);
    assert_eq!(q.base_levels(), base.base_levels());
    assert_local_to_sections(&q, &base, &multi_feed_overlays(l1, l2));
    check_kinematics(&q, 1e-4);
    // Same result as building the overlays on the base directly.
    let mut direct = base.clone();
    for o in multi_feed_overlays(l1, l2) {
        direct.add_overlay(o).unwrap();
    }
    assert_eq!(q, direct);
    // with_replaced_overlays with other sections.
    let other = [Overlay::inside(0.04, 0.08, 0.5 * FEED)];
    let r = q.with_replaced_overlays(&other).unwrap();
    assert_local_to_sections(&r, &base, &other);
    check_kinematics(&r, 1e-4);
    // Duration oracle: only the overlay section changes time, by its closed-form extra time.
    let lim = limits();
    let (sa, sb, f) = (0.04, 0.08, 0.5 * FEED);
    let d = blend_distance(FEED, f, &lim);
    let extra = 2.0 * blend_duration(FEED, f, &lim) + (sb - sa - 2.0 * d) / f - (sb - sa) / FEED;
    assert!((r.duration() - base.duration() - extra).abs() < 1e-12);
}

#[test]
fn clearing_overlays_on_several_feed_levels_restores_the_base_exactly() {
    let base = multi_feed_base();
    let mut p = base.clone();
    for o in multi_feed_overlays(0.6 * FEED, 1.3 * 0.020) {
        p.add_overlay(o).unwrap();
    }
    let empty = p.with_replaced_overlays(&[]).unwrap();
    assert_eq!(empty, base);
    assert_eq!(empty.duration().to_bits(), base.duration().to_bits());
    let mut cleared = p.clone();
    cleared.clear_overlays().unwrap();
    assert_eq!(cleared, base);
    for k in 0..=2000 {
        let t = base.duration() * k as f64 / 2000.0;
        assert_eq!(cleared.eval(t), base.eval(t), "t = {t}");
    }
    check_kinematics(&cleared, 1e-4);
    // Plateau speeds at the three programmed levels survive.
    for (s, v) in [(0.015, 0.010), (0.05, FEED), (0.12, 0.020)] {
        assert_eq!(cleared.plateau_speed_at(s), v);
        assert!((cleared.speed_at(s) - v).abs() < 1e-12, "s = {s}");
    }
}
