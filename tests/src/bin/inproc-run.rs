//! Run a job's initial stage with the three components as threads over the in-process transport and print the
//! wall time per step — the reference of the transport benchmark (`scripts/bench-transport.sh`). With `direct`
//! as fifth argument, the same run without any transport (robot and cutter called in turn in one thread): the
//! compute floor.

use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() == 6 && args[5] == "direct" {
        let (steps, wall) = cosim_tests::run_direct(args[1].as_ref(), &args[3], &args[4])?;
        println!(
            "direct steps {steps} run {wall:.3} s ({:.2} µs/step)",
            wall * 1e6 / steps.max(1) as f64
        );
        return Ok(());
    }
    if args.len() != 5 {
        anyhow::bail!("usage: inproc-run JOB OUT_DIR ROBOT_MODEL CUTTER_ENGINE [direct]");
    }
    let t0 = Instant::now();
    let s = cosim_tests::run_inproc(args[1].as_ref(), args[2].as_ref(), &args[3], &args[4])?;
    let total = t0.elapsed().as_secs_f64();
    let wall = s.runs.first().map_or(0.0, |r| r.wall_s);
    // One CSV row per step, as scripts/bench-transport.sh counts the steps of the iceoryx2 runs.
    let csv = std::fs::read_to_string(std::path::Path::new(&args[2]).join("run_initial.csv"))?;
    let steps = csv.lines().count().saturating_sub(1);
    println!(
        "inproc steps {steps} run {wall:.3} s ({:.2} µs/step), total {total:.3} s",
        wall * 1e6 / steps.max(1) as f64
    );
    Ok(())
}
