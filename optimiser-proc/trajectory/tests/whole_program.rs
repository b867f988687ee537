//! A whole program as one trajectory: passes joined by rapids, exact stops at every junction touching a rapid,
//! rapids at the rapid speed, the Cartesian motion continuous through the stops.

use nalgebra::Vector3;
use trajectory::{parse_str, ParseOptions, ProfileLimits, SpeedProfile, Trajectory};

const TWO_PASSES: &str = "G0 X0 Y0 Z5\nG0 Z1\nG1 Z-1 F300\nG1 X30 F1200\nG0 Z5\nG0 X0\nG0 Z1\nG1 Z-2 F300\nG1 X30 F1200\nG0 Z5\n";

fn limits() -> ProfileLimits {
    ProfileLimits {
        v_max: 0.1,
        a_max: 1.0,
        j_max: 10.0,
    }
}

#[test]
fn the_profile_rests_at_every_stop_and_keeps_its_limits() {
    let prog = parse_str(TWO_PASSES, "two.nc", &ParseOptions::default()).unwrap();
    let traj = Trajectory::from_program(&prog, &Default::default(), limits()).unwrap();
    let stops = traj.path.stops().to_vec();
    // Junctions touching a rapid: G1 X30 → G0 Z5, G0 Z5 → G0 X0, G0 X0 → G0 Z1, G0 Z1 → G1 Z-2.
    assert_eq!(stops.len(), 4, "{stops:?}");
    for &s in &stops {
        let t = traj.profile.time_at(s);
        assert!(
            traj.profile.eval(t).s_dot.abs() < 1e-9,
            "not at rest at the stop s = {s}"
        );
    }
    let sp = traj.sample(1e-4).unwrap();
    let lim = limits();
    let mut top_rapid: f64 = 0.0;
    let mut top_feed: f64 = 0.0;
    for w in sp.windows(2) {
        let p = &w[0];
        assert!(p.s_ddot.abs() <= lim.a_max * (1.0 + 1e-9));
        assert!(p.s_dddot.abs() <= lim.j_max * (1.0 + 1e-9));
        assert!(p.s_dot <= lim.v_max * (1.0 + 1e-12));
        // Cartesian velocity continuous through the exact stops (the speed is zero there): finite differences
        // of the commanded position match the velocity.
        let fd = (w[1].pose.translation.vector - p.pose.translation.vector) / 1e-4;
        assert!(
            (fd - p.linear_velocity).norm() < 2e-3 * lim.a_max.max(1.0),
            "t = {}",
            p.t
        );
        if traj.path.is_rapid_at(p.s) {
            top_rapid = top_rapid.max(p.s_dot);
        } else {
            top_feed = top_feed.max(p.s_dot);
            assert!(
                p.s_dot <= 0.020 * (1.0 + 1e-12),
                "feed move above F1200 at s = {}",
                p.s
            );
        }
    }
    // The 30 mm traverse reaches the rapid speed; the feed moves their F.
    assert!((top_rapid - lim.v_max).abs() < 1e-9, "{top_rapid}");
    assert!((top_feed - 0.020).abs() < 1e-9, "{top_feed}");
    // The end of the program at rest at the end of the last feed move.
    let last = sp.last().unwrap();
    assert!(last.s_dot.abs() < 1e-12);
    assert!((last.pose.translation.vector - Vector3::new(0.030, 0.0, -0.002)).norm() < 1e-12);
}

#[test]
fn stops_split_the_profile_into_runs_and_short_runs_lower_their_plateau() {
    let lim = limits();
    // Without stops: the plain profile, bit for bit.
    let a = SpeedProfile::from_feed_spans(0.15, &[(0.15, 0.0375)], lim).unwrap();
    let b = SpeedProfile::new(0.15, 0.0375, lim).unwrap();
    assert_eq!(a, b);
    // A stop in the middle: two rest-to-rest runs, each its own plateau; a 1 mm run cannot reach 0.1 m/s.
    let p =
        SpeedProfile::from_feed_spans_with_stops(0.101, &[(0.1, 0.05), (0.101, 0.1)], &[0.1], lim)
            .unwrap();
    let t_stop = p.time_at(0.1);
    assert!(p.eval(t_stop).s_dot.abs() < 1e-9);
    let peak = (0..1000)
        .map(|k| {
            p.eval(t_stop + (p.duration() - t_stop) * k as f64 / 1000.0)
                .s_dot
        })
        .fold(0.0, f64::max);
    assert!(peak > 0.0 && peak < 0.05, "{peak}");
    // Stops outside the path or not increasing are refused.
    assert!(SpeedProfile::from_feed_spans_with_stops(0.1, &[(0.1, 0.05)], &[0.2], lim).is_err());
    assert!(
        SpeedProfile::from_feed_spans_with_stops(0.1, &[(0.1, 0.05)], &[0.05, 0.04], lim).is_err()
    );
}
