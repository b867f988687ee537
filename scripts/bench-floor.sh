#!/usr/bin/env bash
# What a co-simulation step costs without its models: the initial co-simulation of one job (default: the paper's
# case) with the flexible or the rigid robot (`--model`), the dexel or the analytic cutter (`--engine`), under the
# strong explicit and the Jacobi coupling, N rounds of the eight variants interleaved, release binaries. The rigid
# robot and the analytic cutter are the floor: the three processes, the transport and the optimiser's recording
# with next to no model. Prints each variant's median wall time (runs[0] of timings.json), its range, µs per step
# and × real time (BENCHMARKS.md, "The floor of a co-simulation step").
#
# usage: scripts/bench-floor.sh [N] [JOB] [WORK_DIR]      (default 5 rounds; run `cargo build --release` first)
set -eu
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
rounds=${1:-5}
job=${2:-$root/optimiser-proc/jobs/paper-case.toml}
work=${3:-$(mktemp -d /tmp/bench-floor.XXXXXX)}
case $rounds in '' | *[!0-9]*) echo "bench-floor.sh: N must be a whole number, got $rounds" >&2; exit 2 ;; esac
bin=$root/target/release
log=$work/runs.txt
: > "$log"
for i in $(seq 1 "$rounds"); do
    for c in strong jacobi; do
        for v in "flexible dexel" "rigid dexel" "flexible analytic" "rigid analytic"; do
            set -- $v
            out=$work/$c-$1-$2
            rm -rf "$out"
            COSIM_BIN_DIR=$bin "$root/scripts/cosim.sh" --no-build --job "$job" --out "$out" \
                --robot "$bin/robot-proc run --model $1 --coupling $c" \
                --cutter "$bin/cutter-proc run --engine $2" -- --quiet --until initial > /dev/null 2>&1
            python3 - "$c $1 $2" "$out" >> "$log" <<'P'
import json, sys
t = json.load(open(sys.argv[2] + "/timings.json"))
s = json.load(open(sys.argv[2] + "/summary.json"))
r = t["runs"][0]
print(sys.argv[1], r["wall_s"], r["steps_run"], s["dt_s"])
P
        done
    done
done
python3 - "$log" <<'P'
import statistics, sys
runs = {}
for line in open(sys.argv[1]):
    c, m, e, w, n, dt = line.split()
    runs.setdefault((c, m, e), []).append((float(w), int(n), float(dt)))
print("coupling  robot     cutter    median s  (range)          us/step  x real time")
for (c, m, e), v in runs.items():
    w = [x[0] for x in v]
    med, n, dt = statistics.median(w), v[0][1], v[0][2]
    print(f"{c:9} {m:9} {e:9} {med:8.3f}  ({min(w):.3f}-{max(w):.3f})  {med / n * 1e6:7.1f}  {n * dt / med:6.2f}")
P
