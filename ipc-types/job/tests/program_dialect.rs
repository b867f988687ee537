//! A CAM program in the milling posts' dialect through the job: a Fusion 360-style program (header G28, tool
//! change, spindle, work offset, G43 H, coolant, program end) loads with its job file and gives a single-pass
//! trajectory; a program with several bad lines is refused with every error on its own `file:line:` line.

mod common;

use common::program_job;
use job::{Job, JobError};

/// A Fusion 360 (Fanuc post) single pass: approach, plunge, a line, a quarter circle, a line, retract.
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

const PATH: &str = "program = \"fusion.nc\"\nprogram_origin_mm = [1365.0, 0.0, 330.0]\n\
                    tool_axis = [0.0, 0.0, -1.0]\n";

#[test]
fn fusion_program_gives_a_single_pass_trajectory() {
    let src = program_job("fusion", PATH, &[("fusion.nc", FUSION)]);
    let job = Job::parse(&src).unwrap_or_else(|e| panic!("{e}"));
    let program = job.program.as_ref().expect("a program job");
    assert_eq!(program.passes().len(), 1);
    assert_eq!(program.work_offset, Some(54));
    assert!(program
        .feed_blocks()
        .all(|b| b.tool == Some(1) && b.spindle == trajectory::Spindle::Cw));
    // From the plunge (program (-15, 0, 5) mm) to the end of the last line (program (30, 30, -2) mm).
    let (a, b) = job.path_endpoints();
    for (got, hand) in [(a, [1.350, 0.0, 0.335]), (b, [1.395, 0.030, 0.328])] {
        for i in 0..3 {
            assert!((got[i] - hand[i]).abs() < 1e-12, "{got:?} vs {hand:?}");
        }
    }
    let traj = job.try_trajectory().expect("the pass builds a trajectory");
    let length = 0.007 + 0.035 + 0.010 * std::f64::consts::PI / 2.0 + 0.020;
    assert!(
        (traj.path.length() - length).abs() < 1e-4,
        "{}",
        traj.path.length()
    );
    assert!(job.trajectory(&src).is_ok());
}

#[test]
fn every_program_error_on_its_own_line() {
    let nc = "G21 G90\nG41 G1 X1 F100\nG1 X2\nG81 X3 Y3 Z-1 R1\nG80\nG55\nG1 X4\nG54\nM30\n";
    let src = program_job("bad", PATH, &[("fusion.nc", nc)]);
    let e = Job::parse(&src).unwrap_err();
    let JobError::Program { file, errors, .. } = &e else {
        panic!("expected several program errors, got {e}");
    };
    assert!(file.ends_with("fusion.nc"), "{file}");
    assert_eq!(errors.iter().map(|e| e.line).collect::<Vec<_>>(), [2, 4, 8]);
    let shown = e.to_string();
    for (line, word) in [(2, "G41"), (4, "G81"), (8, "G54")] {
        assert!(
            shown
                .lines()
                .any(|l| l.contains(&format!("fusion.nc:{line}: ")) && l.contains(word)),
            "{shown}"
        );
    }
    // A single error stays a located parse error.
    let src = program_job(
        "one",
        PATH,
        &[("fusion.nc", "G21\nG0 X0\nG1 X1 F100\nG18\n")],
    );
    match Job::parse(&src).unwrap_err() {
        JobError::Parse {
            file,
            line,
            message,
        } => {
            assert!(
                file.ends_with("fusion.nc") && line == 4 && message.contains("G18"),
                "{message}"
            );
        }
        e => panic!("expected one parse error, got {e}"),
    }
}
