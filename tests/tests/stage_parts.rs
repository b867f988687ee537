//! `-- --stage-parts`: the optimiser keeps each stage's actual TCP states (`tcp_<stage>.csv`) and the launcher
//! cuts each stage's machined part from them (`part_<stage>.stl`, `forces_<stage>.csv`) beside the final one:
//! the last stage's part is the final `part.stl` byte for byte, the initial stage's is another surface (its tool
//! deflected differently), and every file is listed in the manifest and gone after a rerun without the option.

use std::time::Duration;

use cosim_tests::*;

#[test]
fn each_stage_gets_its_machined_part() {
    let out = scratch("stage-parts");
    let j = job("tests/jobs/short.toml");
    let args = ["--", "--quiet", "--until", "compensated", "--stage-parts"];
    let o = launch(&j, &out, &args, Duration::from_secs(600)).unwrap();
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    let read = |n: &str| std::fs::read(out.join(n)).unwrap_or_else(|e| panic!("{n}: {e}"));
    let (initial, compensated, last) = (
        read("part_initial.stl"),
        read("part_compensated.stl"),
        read("part.stl"),
    );
    assert!(compensated == last, "the last stage's part is part.stl");
    assert!(initial != compensated, "the stages cut different surfaces");
    assert!(initial.len() > 84 && read("forces_initial.csv").len() > 100);
    let manifest = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    for n in [
        "tcp_initial.csv",
        "tcp_compensated.csv",
        "part_initial.stl",
        "part_compensated.stl",
        "forces_compensated.csv",
    ] {
        assert!(manifest.contains(&format!("\"{n}\"")), "{n} in {manifest}");
    }
    let o = launch(
        &j,
        &out,
        &["--", "--quiet", "--until", "initial"],
        Duration::from_secs(600),
    )
    .unwrap();
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    for n in [
        "tcp_initial.csv",
        "part_initial.stl",
        "part_compensated.stl",
    ] {
        assert!(!out.join(n).exists(), "{n} left from the first run");
    }
}
