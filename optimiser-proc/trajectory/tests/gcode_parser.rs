//! Pins the G-code parser: SI conversion (mm, inch, mm/min, rpm), modal state (G90/G91, motion, feed),
//! comments and line numbers, arc centres from I/J and R (both signs, both directions, full circles, helices),
//! and the error messages (file:line, offending word) for unsupported words, malformed numbers, arc radius
//! mismatch, missing feed.

use std::f64::consts::PI;

use approx::assert_relative_eq;
use nalgebra::Vector3;
use trajectory::{parse_str, MotionKind, ParseOptions, TrajectoryError};

fn assert_vec_close(a: Vector3<f64>, b: Vector3<f64>, tol: f64) {
    assert!((a - b).norm() <= tol, "{a:?} vs {b:?} (tol {tol})");
}

fn parse(text: &str) -> trajectory::Program {
    parse_str(text, "test.nc", &ParseOptions::default()).expect("valid program")
}

fn parse_err(text: &str) -> (usize, String) {
    match parse_str(text, "test.nc", &ParseOptions::default()) {
        Err(TrajectoryError::Parse {
            file,
            line,
            message,
        }) => {
            assert_eq!(file, "test.nc");
            (line, message)
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
}

#[test]
fn units_feed_spindle_and_modal_state() {
    let p = parse(
        "%\n\
         N10 G21 G90 G17 (metric, absolute)\n\
         N20 S11250 M3 ; spindle on\n\
         N30 G0 X10 Y-5 Z2\n\
         N40 G1 Z-2 F2250\n\
         N50 X110\n\
         N60 G91 Y1.5\n\
         N70 G20 G1 X1 F60\n\
         M30\n\
         %\n",
    );
    assert_eq!(p.blocks.len(), 5);
    let b = &p.blocks;
    assert_eq!(b[0].kind, MotionKind::Rapid);
    assert_eq!(b[0].line, 4);
    assert_vec_close(b[0].end, Vector3::new(0.010, -0.005, 0.002), 1e-15);
    assert!(b[0].feed.is_none());
    // F2250 mm/min = 37.5 mm/s.
    assert_relative_eq!(b[1].feed.unwrap(), 0.0375, epsilon = 1e-15);
    assert_relative_eq!(b[1].end.z, -0.002, epsilon = 1e-15);
    // Modal G1 and F on N50.
    assert_eq!(b[2].kind, MotionKind::Linear);
    assert_vec_close(b[2].end, Vector3::new(0.110, -0.005, -0.002), 1e-15);
    assert_relative_eq!(b[2].feed.unwrap(), 0.0375, epsilon = 1e-15);
    // 11250 rpm = 1178.1 rad/s.
    assert_relative_eq!(
        b[2].spindle_speed.unwrap(),
        11250.0 * 2.0 * PI / 60.0,
        epsilon = 1e-9
    );
    // G91: incremental.
    assert_vec_close(b[3].end, Vector3::new(0.110, -0.0035, -0.002), 1e-15);
    // G20: inch, incremental X1 = 25.4 mm; F60 in/min = 25.4 mm/s.
    assert_relative_eq!(b[4].end.x, 0.1354, epsilon = 1e-15);
    assert_relative_eq!(b[4].feed.unwrap(), 0.0254, epsilon = 1e-15);
    assert_vec_close(b[4].start, b[3].end, 0.0);
    // M3 and M30 are warnings.
    assert!(p
        .warnings
        .iter()
        .any(|w| w.line == 3 && w.message.contains("M3")));
    assert!(p
        .warnings
        .iter()
        .any(|w| w.line == 9 && w.message.contains("M30")));
    assert_eq!(p.passes().len(), 1);
    assert_eq!(p.passes()[0].len(), 4);
}

#[test]
fn text_after_program_end_is_ignored_with_a_warning() {
    let p = parse("G1 X1 F100\nM2\nG1 X5 Q7\n");
    assert_eq!(p.blocks.len(), 1);
    assert!(p
        .warnings
        .iter()
        .any(|w| w.line == 2 && w.message.contains("ignored")));
}

#[test]
fn harmless_preamble_words_are_warnings() {
    let p = parse("O1000\nG90 G94 G17 G40 G49 G80\nG54\nT1 M6\nG64\nG1 X1 F100\n");
    assert_eq!(p.blocks.len(), 1);
    for code in [
        "O1000", "G94", "G40", "G49", "G80", "G54", "T1", "M6", "G64",
    ] {
        assert!(
            p.warnings.iter().any(|w| w.message.contains(code)),
            "no warning for {code}: {:?}",
            p.warnings
        );
    }
}

#[test]
fn arc_ij_ccw_quarter_circle() {
    // Start (10, 0), centre (0, 0), end (0, 10), CCW: sweep +π/2, radius 10 mm.
    let p = parse("G0 X10 Y0\nG3 X0 Y10 I-10 J0 F600\n");
    let b = &p.blocks[1];
    let MotionKind::Arc {
        center,
        radius_start,
        radius_end,
        sweep,
        ..
    } = b.kind
    else {
        panic!("not an arc")
    };
    assert_relative_eq!(center.x, 0.0, epsilon = 1e-15);
    assert_relative_eq!(center.y, 0.0, epsilon = 1e-15);
    assert_relative_eq!(radius_start, 0.010, epsilon = 1e-15);
    assert_relative_eq!(radius_end, 0.010, epsilon = 1e-15);
    assert_relative_eq!(sweep, PI / 2.0, epsilon = 1e-12);
    assert_relative_eq!(b.length(), 0.010 * PI / 2.0, epsilon = 1e-15);
    // Midpoint at 45°.
    let m = b.point_at(0.5);
    assert_relative_eq!(m.x, 0.010 / 2f64.sqrt(), epsilon = 1e-15);
    assert_relative_eq!(m.y, 0.010 / 2f64.sqrt(), epsilon = 1e-15);
}

#[test]
fn arc_ij_cw_goes_the_other_way() {
    // Same end points, G2: the 3/4 circle through (0, -10) and (-10, 0).
    let p = parse("G0 X10 Y0\nG2 X0 Y10 I-10 J0 F600\n");
    let b = &p.blocks[1];
    let MotionKind::Arc { sweep, .. } = b.kind else {
        panic!("not an arc")
    };
    assert_relative_eq!(sweep, -1.5 * PI, epsilon = 1e-12);
    let m = b.point_at(1.0 / 3.0);
    assert_relative_eq!(m.x, 0.0, epsilon = 1e-15);
    assert_relative_eq!(m.y, -0.010, epsilon = 1e-15);
}

#[test]
fn arc_r_format_minor_and_major() {
    // Chord (10,0) → (0,10), R10: minor arc (90°) is centred at (0,0) for G3; R-10 is the 270° arc centred
    // at (10, 10).
    let minor = parse("G0 X10 Y0\nG3 X0 Y10 R10 F600\n");
    let MotionKind::Arc { center, sweep, .. } = minor.blocks[1].kind else {
        panic!()
    };
    assert_relative_eq!(center.x, 0.0, epsilon = 1e-12);
    assert_relative_eq!(center.y, 0.0, epsilon = 1e-12);
    assert_relative_eq!(sweep, PI / 2.0, epsilon = 1e-9);
    let major = parse("G0 X10 Y0\nG3 X0 Y10 R-10 F600\n");
    let MotionKind::Arc { center, sweep, .. } = major.blocks[1].kind else {
        panic!()
    };
    assert_relative_eq!(center.x, 0.010, epsilon = 1e-12);
    assert_relative_eq!(center.y, 0.010, epsilon = 1e-12);
    assert_relative_eq!(sweep, 1.5 * PI, epsilon = 1e-9);
    // G2 minor with R10: centre (10, 10), sweep −π/2.
    let cw = parse("G0 X10 Y0\nG2 X0 Y10 R10 F600\n");
    let MotionKind::Arc { center, sweep, .. } = cw.blocks[1].kind else {
        panic!()
    };
    assert_relative_eq!(center.x, 0.010, epsilon = 1e-12);
    assert_relative_eq!(center.y, 0.010, epsilon = 1e-12);
    assert_relative_eq!(sweep, -PI / 2.0, epsilon = 1e-9);
}

#[test]
fn full_circle_and_helix() {
    let p = parse("G0 X5 Y0 Z0\nG2 I-5 J0 Z-2 F300\n");
    let b = &p.blocks[1];
    let MotionKind::Arc { sweep, .. } = b.kind else {
        panic!()
    };
    assert_relative_eq!(sweep, -2.0 * PI, epsilon = 1e-15);
    assert_vec_close(b.end, Vector3::new(0.005, 0.0, -0.002), 1e-15);
    let expected = ((0.005 * 2.0 * PI).powi(2) + 0.002f64.powi(2)).sqrt();
    assert_relative_eq!(b.length(), expected, epsilon = 1e-15);
    assert_vec_close(b.point_at(0.5), Vector3::new(-0.005, 0.0, -0.001), 1e-15);
}

#[test]
fn error_unsupported_words_name_line_and_word() {
    let (line, msg) = parse_err("G21\nG1 X1 F100\nG1 X2 Q5\n");
    assert_eq!(line, 3);
    assert!(msg.contains("unsupported word 'Q5'"), "{msg}");
    let (line, msg) = parse_err("G1 X1 F100\nG18\n");
    assert_eq!(line, 2);
    assert!(msg.contains("'G18'") && msg.contains("G17"), "{msg}");
    let (line, msg) = parse_err("G1 X1 F100\n\nG41 D1\n");
    assert_eq!(line, 3);
    assert!(msg.contains("'G41'"), "{msg}");
    let (_, msg) = parse_err("G1 X1 A30 F100\n");
    assert!(msg.contains("'A30'"), "{msg}");
    let (_, msg) = parse_err("#1=5\n");
    assert!(msg.contains("parameters"), "{msg}");
    let (_, msg) = parse_err("G1 X1 F100 G2\n");
    assert!(msg.contains("two motion words"), "{msg}");
}

#[test]
fn error_malformed_numbers() {
    let (line, msg) = parse_err("G1 X1 F100\nG1 X1.2.3\n");
    assert_eq!(line, 2);
    assert!(
        msg.contains("malformed number") && msg.contains("X1.2.3"),
        "{msg}"
    );
    let (line, msg) = parse_err("G1 X1 F100\n\nG1 Xabc\n");
    assert_eq!(line, 3);
    assert!(msg.contains("'X' has no number"), "{msg}");
    let (_, msg) = parse_err("G1 X- F100\n");
    assert!(msg.contains("malformed number"), "{msg}");
    let (line, msg) = parse_err("G1 X1 (unclosed comment\n");
    assert_eq!(line, 1);
    assert!(msg.contains("unclosed comment"), "{msg}");
}

#[test]
fn error_arc_radius_mismatch() {
    // Centre (0,0): start radius 10, end (0, 10.1) radius 10.1 mm > 0.005 mm tolerance.
    let (line, msg) = parse_err("G0 X10 Y0\nG1 F600\nG3 X0 Y10.1 I-10 J0\n");
    assert_eq!(line, 3);
    assert!(msg.contains("arc radius mismatch"), "{msg}");
    assert!(
        msg.contains("10.000000") && msg.contains("10.100000"),
        "{msg}"
    );
    // 0.001 mm mismatch is within tolerance: accepted, end point reached exactly.
    let p = parse("G0 X10 Y0\nG3 X0 Y10.001 I-10 J0 F600\n");
    let b = &p.blocks[1];
    assert_vec_close(b.point_at(1.0), b.end, 1e-15);
    // Tighter tolerance rejects it.
    let opts = ParseOptions {
        arc_radius_tolerance: 1e-7,
        ..ParseOptions::default()
    };
    assert!(parse_str("G0 X10 Y0\nG3 X0 Y10.001 I-10 J0 F600\n", "t", &opts).is_err());
    // R too small for the chord.
    let (_, msg) = parse_err("G0 X10 Y0\nG3 X0 Y10 R5 F600\n");
    assert!(msg.contains("too small"), "{msg}");
}

#[test]
fn error_missing_feed_and_motion_mode() {
    let (line, msg) = parse_err("G21 G90\nG0 X5\nG1 X10\n");
    assert_eq!(line, 3);
    assert!(msg.contains("without a feed rate"), "{msg}");
    let (line, msg) = parse_err("G21\nX5 Y2\n");
    assert_eq!(line, 2);
    assert!(msg.contains("without an active motion mode"), "{msg}");
    let (_, msg) = parse_err("G1 X1 F0\n");
    assert!(msg.contains("feed must be positive"), "{msg}");
    let (_, msg) = parse_err("G1 X1 X2 F100\n");
    assert!(msg.contains("repeated"), "{msg}");
    let (_, msg) = parse_err("G1 X1 I2 F100\n");
    assert!(msg.contains("outside a G2/G3"), "{msg}");
}

#[test]
fn display_of_parse_error_has_file_and_line() {
    let e = parse_str(
        "G1 X1 F100\nG1 X1.2.3\n",
        "part.nc",
        &ParseOptions::default(),
    )
    .unwrap_err();
    assert!(e.to_string().starts_with("part.nc:2: "), "{e}");
}

#[test]
fn parse_file_reports_io_and_file_name() {
    let missing = std::env::temp_dir().join("trajectory-test-does-not-exist.nc");
    assert!(matches!(
        trajectory::parse_file(&missing, &ParseOptions::default()),
        Err(TrajectoryError::Io { .. })
    ));
    let path = std::env::temp_dir().join(format!("trajectory-test-{}.nc", std::process::id()));
    std::fs::write(&path, "G21 G90\nG0 X0 Y0\nG1 X150 F2250\nG1 X151 P3\n").unwrap();
    let err = trajectory::parse_file(&path, &ParseOptions::default()).unwrap_err();
    std::fs::remove_file(&path).ok();
    match err {
        TrajectoryError::Parse {
            file,
            line,
            message,
        } => {
            assert!(file.ends_with(".nc"), "{file}");
            assert_eq!(line, 4);
            assert!(message.contains("'P3'"), "{message}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn exponent_notation_is_refused_as_such() {
    let (line, msg) = parse_err("G21\nG1 X7.5e1 F100\n");
    assert_eq!(line, 2);
    assert!(
        msg.contains("'X7.5e1': exponent notation is not G-code (write X75)"),
        "{msg}"
    );
    let (_, msg) = parse_err("G1 X1 F1.2E-3\n");
    assert!(
        msg.contains("'F1.2E-3'") && msg.contains("exponent"),
        "{msg}"
    );
}
