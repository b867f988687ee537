#!/usr/bin/env bash
# Strong explicit vs Jacobi coupling of the robot to the cutter on one job (default: the paper's case), release
# binaries: three initial co-simulations of each, alternating, then one whole workflow of each. Prints each
# co-simulation's wall time and the stage metrics (BENCHMARKS.md, "Jacobi coupling").
#
# usage: scripts/bench-coupling.sh [JOB] [WORK_DIR]      (builds nothing: run `cargo build --release` first)
set -eu
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
job=${1:-$root/optimiser-proc/jobs/paper-case.toml}
work=${2:-$(mktemp -d /tmp/bench-coupling.XXXXXX)}
bin=$root/target/release
show() {
    python3 - "$@" <<'P'
import json, sys
c, d, whole = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
t = json.load(open(d + "/timings.json"))
s = json.load(open(d + "/summary.json"))
if whole:
    print(c, "workflow %.2f s" % t["wall_s"],
          {k: (round(v["cord_error_um"], 2), round(v["accumulated_error_mm2"], 5)) for k, v in s["stages"].items()})
else:
    m = s["stages"]["initial"]
    print(c, "co-simulation %.3f s" % t["runs"][0]["wall_s"], "cord %.4f um" % m["cord_error_um"],
          "accumulated %.6f mm2" % m["accumulated_error_mm2"], "cycle %s s" % m["cycle_time_s"])
P
}
for i in 1 2 3; do
    for c in strong jacobi; do
        COSIM_BIN_DIR=$bin "$root/scripts/cosim.sh" --no-build --job "$job" --out "$work/$c-$i" \
            --robot "$bin/robot-proc run --coupling $c" -- --quiet --until initial >/dev/null 2>&1
        show "$c" "$work/$c-$i" 0
    done
done
for c in strong jacobi; do
    COSIM_BIN_DIR=$bin "$root/scripts/cosim.sh" --no-build --job "$job" --out "$work/$c-whole" \
        --robot "$bin/robot-proc run --coupling $c" -- --quiet >/dev/null 2>&1
    show "$c" "$work/$c-whole" 1
done
