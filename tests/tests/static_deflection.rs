//! Static deflection through the coupling: a test-double cutter process applies a constant TCP force (ramped
//! in) to the flexible robot process while the optimiser streams an almost stationary path; the settled TCP
//! deflection equals the one `robot-proc analyse` predicts from the model's compliance (an independent path:
//! linearised statics, no time integration) within 1 %.

use std::process::Command;
use std::time::Duration;

use cosim_tests::*;

fn json_number_array(text: &str, key: &str) -> Vec<f64> {
    let i = text
        .find(&format!("\"{key}\""))
        .unwrap_or_else(|| panic!("{key} in JSON"));
    let rest = &text[i..];
    let a = rest.find('[').unwrap();
    let b = rest.find(']').unwrap();
    rest[a + 1..b]
        .split(',')
        .map(|x| x.trim().parse().unwrap())
        .collect()
}

#[test]
fn constant_force_through_the_coupling_matches_the_analysed_deflection() {
    let dir = scratch("static");
    // The case pose, a 0.6 mm path at f_z = 0.001 mm (0.375 mm/s): 1.6 s nearly at rest. The stock moves under
    // the pass (a job must meet its stock; the test-double cutter ignores it).
    let text = std::fs::read_to_string(job("tests/jobs/short.toml")).unwrap();
    let text = text
        .replace("feed_per_tooth_mm = 0.1", "feed_per_tooth_mm = 0.001")
        .replace("min_mm = [1457.44,", "min_mm = [1484.44,")
        .replace("max_mm = [1463.44,", "max_mm = [1490.44,")
        .replace(
            "start_mm = [1450.44, 0.0, 304.07]",
            "start_mm = [1487.44, 0.0, 304.07]",
        )
        .replace(
            "end_mm = [1470.44, 0.0, 304.07]",
            "end_mm = [1488.04, 0.0, 304.07]",
        );
    let jp = dir.join("static.toml");
    std::fs::write(&jp, text).unwrap();
    let force = [0.0, 200.0, 0.0];

    let an = wait_limit(
        spawn(
            Command::new(bin("robot-proc").unwrap())
                .args(["analyse", "--json", "--force-n", "0,200,0", "--job"])
                .arg(&jp),
        )
        .unwrap(),
        Duration::from_secs(60),
    )
    .unwrap()
    .0;
    assert_eq!(code(&an), Some(0), "{}", stderr(&an));
    let json = String::from_utf8_lossy(&an.stdout).into_owned();
    let dj = &json[json.find("\"deflection\"").unwrap()..];
    let predicted = json_number_array(dj, "translation_m");

    let cutter = format!(
        "{} --force-n 0,200,0 --ramp-s 0.5",
        bin("const-force-cutter").unwrap().display()
    );
    let out = dir.join("res");
    let o = launch(
        &jp,
        &out,
        &["--cutter", &cutter, "--", "--until", "initial"],
        Duration::from_secs(120),
    )
    .unwrap();
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("run_initial.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (t, ex) = (col("t_s"), col("error_x_m"));
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    // Average over the last 0.34 s (four periods of the lowest mode) of the hold.
    let t_end = rows.last().unwrap()[t];
    let tail: Vec<&Vec<f64>> = rows.iter().filter(|r| r[t] > t_end - 0.34).collect();
    let measured: Vec<f64> = (0..3)
        .map(|k| -tail.iter().map(|r| r[ex + k]).sum::<f64>() / tail.len() as f64)
        .collect();
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let diff: Vec<f64> = measured
        .iter()
        .zip(&predicted)
        .map(|(m, p)| m - p)
        .collect();
    assert!(
        norm(&predicted) > 100e-6,
        "a 200 N force deflects the TCP by more than 0.1 mm: {predicted:?}"
    );
    assert!(
        norm(&diff) < 0.01 * norm(&predicted),
        "deflection through the coupling {measured:?} vs analyse {predicted:?} (force {force:?} N)"
    );
}
