//! Pins the 3-axis milling dialect of the G-code reader: a Fusion 360-style program (header, tool change,
//! spindle, work offset, coolant, G43 H, G28 retracts, program end) reads to its feed blocks in the program frame
//! with the tool, spindle sense and length offset recorded and the G28 lines warned; G53 and the safe height; and
//! the located, explained refusals (G41, canned cycles, G18, parameters, macros, subprograms, A axis, a second work
//! offset), every error of a program in one run.

use std::f64::consts::PI;

use nalgebra::Vector3;
use trajectory::{
    parse_str, MotionKind, ParseOptions, Path, PathParameters, Program, Spindle, TrajectoryError,
};

/// The shape of a Fusion 360 (Fanuc post) single-pass program: approach, plunge, a line, a quarter circle G3
/// about (20, 10) mm, a line, retract.
const FUSION: &str = "%
O1001 (EDGE PASS)
(T1  D=10. CR=0. - ZMIN=-2. - FLAT END MILL)
G90 G94 G17
G21
G28 G91 Z0.
G90

(2D CONTOUR1)
T1 M6
S11250 M3
G54
M8
G0 X-15. Y0.
G43 Z15. H1
G0 Z5.
G1 Z-2. F300.
G1 X20. F2250.
G3 X30. Y10. I0. J10.
G1 Y30.
G0 Z15.
M9
G28 G91 Z0.
M5
M30
%
";

fn parse(text: &str) -> Program {
    parse_str(text, "test.nc", &ParseOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn close(a: Vector3<f64>, b: [f64; 3]) -> bool {
    (a - Vector3::from(b)).norm() < 1e-12
}

/// The single error of a program: (line, message).
fn error(text: &str) -> (usize, String) {
    match parse_str(text, "test.nc", &ParseOptions::default()) {
        Err(TrajectoryError::Parse {
            file,
            line,
            message,
        }) => {
            assert_eq!(file, "test.nc");
            (line, message)
        }
        other => panic!("expected one parse error, got {other:?}"),
    }
}

#[test]
fn fusion_program_reads_to_its_feed_blocks() {
    let p = parse(FUSION);
    let feeds: Vec<_> = p.feed_blocks().collect();
    assert_eq!(feeds.len(), 4);
    // (line, start, end, feed) in m and m/s, program frame.
    let expected = [
        (17, [-0.015, 0.0, 0.005], [-0.015, 0.0, -0.002], 0.005),
        (18, [-0.015, 0.0, -0.002], [0.020, 0.0, -0.002], 0.0375),
        (19, [0.020, 0.0, -0.002], [0.030, 0.010, -0.002], 0.0375),
        (20, [0.030, 0.010, -0.002], [0.030, 0.030, -0.002], 0.0375),
    ];
    for (b, (line, start, end, feed)) in feeds.iter().zip(expected) {
        assert_eq!(b.line, line);
        assert!(close(b.start, start) && close(b.end, end), "{b:?}");
        assert!((b.feed.unwrap() - feed).abs() < 1e-15, "{b:?}");
        assert_eq!(b.tool, Some(1));
        assert_eq!(b.length_offset, Some(1));
        assert_eq!(b.spindle, Spindle::Cw);
        assert!((b.spindle_speed.unwrap() - 11250.0 * PI / 30.0).abs() < 1e-9);
    }
    let MotionKind::Arc {
        center,
        radius_start,
        sweep,
        ..
    } = feeds[2].kind
    else {
        panic!("line 19 is not an arc: {:?}", feeds[2]);
    };
    assert!((center - nalgebra::Vector2::new(0.020, 0.010)).norm() < 1e-15);
    assert!((radius_start - 0.010).abs() < 1e-15 && (sweep - PI / 2.0).abs() < 1e-12);
    assert_eq!(p.work_offset, Some(54));
    assert_eq!(p.passes().len(), 1);
    // The header G28 retracts to the highest Z of the program (15 mm) at the start position; the last one is
    // already there (no block). Before T1 M6 no tool is active, and the spindle is stopped.
    let first = &p.blocks[0];
    assert_eq!(first.kind, MotionKind::Rapid);
    assert_eq!(first.line, 6);
    assert!(close(first.end, [0.0, 0.0, 0.015]), "{first:?}");
    assert_eq!((first.tool, first.spindle), (None, Spindle::Off));
    assert!(p.blocks.iter().all(|b| b.line != 23));
    for line in [6, 23] {
        assert!(
            p.warnings.iter().any(|w| w.line == line
                && w.message.contains("G28")
                && w.message.contains("rapid")),
            "no G28 warning on line {line}: {:?}",
            p.warnings
        );
    }
    // The G91 of the G28 line is modal: the following G90 restores absolute coordinates.
    let approach = &p.blocks[1];
    assert!(close(approach.end, [-0.015, 0.0, 0.015]), "{approach:?}");
    // The machining pass builds a path from the plunge to the end of the last line (its length that of the blocks
    // but for the rounding of the plunge corner inside its two 1 mm sections).
    let path = Path::from_program(&p, &PathParameters::default()).expect("one pass");
    assert!(close(path.position(0.0), [-0.015, 0.0, 0.005]));
    assert!(close(path.position(path.length()), [0.030, 0.030, -0.002]));
    let length = 0.007 + 0.035 + 0.010 * PI / 2.0 + 0.020;
    assert!((path.length() - length).abs() < 1e-4, "{}", path.length());
}

#[test]
fn safe_height_option_and_g53() {
    let opts = ParseOptions {
        safe_z: Some(0.050),
        ..ParseOptions::default()
    };
    let p = parse_str(FUSION, "test.nc", &opts).unwrap();
    let last = p.blocks.last().unwrap();
    assert_eq!((last.line, last.kind), (23, MotionKind::Rapid));
    assert!(close(last.start, [0.030, 0.030, 0.015]) && close(last.end, [0.030, 0.030, 0.050]));
    // Haas / Mastercam style: G53 G0 Z0. (machine Z home), with X/Y parking noted as not simulated.
    let p = parse("G0 X0 Y0 Z2\nG1 Z-1 F100\nG1 X10\nG53 G0 Z0.\nG53 X-100. Y0.\nM30\n");
    let last = p.blocks.last().unwrap();
    assert_eq!((last.line, last.kind), (4, MotionKind::Rapid));
    assert!(close(last.end, [0.010, 0.0, 0.002]), "{last:?}");
    assert!(p
        .warnings
        .iter()
        .any(|w| w.line == 5 && w.message.contains("G53") && w.message.contains("X/Y")));
    let (line, msg) = error("G0 X0 Y0 Z2\nG28 G1 Z5\n");
    assert_eq!(line, 2);
    assert!(msg.contains("G28") && msg.contains("G1"), "{msg}");
}

#[test]
fn tool_spindle_and_length_offset_are_recorded() {
    let p = parse(
        "T3 M6\nG43 H5 G0 X0 Y0 Z5\nM4 S8000\nG1 Z-1 F100\nM5\nG1 X5\nT4\nG1 X6\nM6\nG49\nG1 X7\nG43\nG1 X8\n",
    );
    let b = &p.blocks;
    assert_eq!(
        (b[0].tool, b[0].length_offset, b[0].spindle),
        (Some(3), Some(5), Spindle::Off)
    );
    assert!(p
        .warnings
        .iter()
        .any(|w| w.line == 2 && w.message.contains("H5") && w.message.contains("T3")));
    assert_eq!(b[1].spindle, Spindle::Ccw);
    assert_eq!(b[2].spindle, Spindle::Off);
    // T4 is selected, active at the next M6.
    assert_eq!(b[3].tool, Some(3));
    assert_eq!((b[4].tool, b[4].length_offset), (Some(4), None));
    // G43 without H takes the active tool's offset.
    assert_eq!(b[5].length_offset, Some(4));
}

#[test]
fn refusals_are_located_and_explained() {
    let (line, msg) = error("G1 X1 F100\nG41 D1 G1 X5\nG40\n");
    assert_eq!(line, 2);
    assert!(
        msg.contains("'G41'") && msg.contains("compensation in computer"),
        "{msg}"
    );
    // A canned cycle is one error: its R, its repeated positions and G80 add none.
    let (line, msg) = error("G0 X0 Y0 Z5\nG81 X10 Y10 Z-5 R2 F100\nX20\nG80\nG0 Z10\n");
    assert_eq!(line, 2);
    assert!(
        msg.contains("'G81'") && msg.contains("canned cycle"),
        "{msg}"
    );
    let (line, msg) = error("G21\nG18 G2 X1 Z1 I1 K0\n");
    assert_eq!(line, 2);
    assert!(msg.contains("'G18'") && msg.contains("G17"), "{msg}");
    let (line, msg) = error("G21\n#1=2\n");
    assert_eq!(line, 2);
    assert!(msg.contains('#') && msg.contains("parameters"), "{msg}");
    let (line, msg) = error("G21\nG0 X0\nIF [#1 GT 2] GOTO 10\n");
    assert_eq!(line, 3);
    assert!(msg.contains("'IF'") && msg.contains("macro"), "{msg}");
    let (line, msg) = error("G21\nM98 P1000\n");
    assert_eq!(line, 2);
    assert!(msg.contains("'M98'") && msg.contains("subprogram"), "{msg}");
    let (line, msg) = error("G21\nG1 X1 A30. F100\n");
    assert_eq!(line, 2);
    assert!(msg.contains("'A30.'"), "{msg}");
    let (line, msg) = error("G54\nG0 X0 Y0\nG1 X1 F100\nG54\nG55\nG1 X2\n");
    assert_eq!(line, 5);
    assert!(
        msg.contains("'G55'") && msg.contains("G54 (line 1)"),
        "{msg}"
    );
}

#[test]
fn every_error_of_a_program_in_one_run() {
    let text = "G21 G90\nG41 G1 X1 F100\nG1 X2\nG81 X3 Y3 Z-1 R1\nG80\nG1 X4 A5\nM30\n";
    let e = parse_str(text, "test.nc", &ParseOptions::default()).unwrap_err();
    let TrajectoryError::ParseMany {
        file,
        errors,
        omitted,
    } = &e
    else {
        panic!("expected several errors, got {e:?}");
    };
    assert_eq!(file, "test.nc");
    assert_eq!(omitted, &0);
    let lines: Vec<usize> = errors.iter().map(|e| e.line).collect();
    assert_eq!(lines, [2, 4, 6]);
    let shown = e.to_string();
    for (line, word) in [(2, "G41"), (4, "G81"), (6, "A5")] {
        assert!(
            shown
                .lines()
                .any(|l| l.starts_with(&format!("test.nc:{line}: ")) && l.contains(word)),
            "{shown}"
        );
    }
    // At most MAX_ERRORS are listed; the others are counted.
    let many = "G1 X1 F100 A1\n".repeat(trajectory::gcode::MAX_ERRORS + 5);
    let e = parse_str(&many, "many.nc", &ParseOptions::default()).unwrap_err();
    let TrajectoryError::ParseMany {
        errors, omitted, ..
    } = &e
    else {
        panic!("{e:?}");
    };
    assert_eq!((errors.len(), *omitted), (trajectory::gcode::MAX_ERRORS, 5));
    assert!(e.to_string().contains("5 more"), "{e}");
}
