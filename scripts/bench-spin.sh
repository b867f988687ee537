#!/usr/bin/env bash
# Spin-time study (BENCHMARKS.md, "Spin time"): the paper's case (--until initial) with the robot and the cutter
# spinning SPIN µs before blocking, each value interleaved N times in one session; prints the median µs/step of
# each. MODELS: "real" (flexible robot + dexel cutter, the shipped ones) or "cheap" (rigid + analytic).
# Load the machine yourself (e.g. `yes > /dev/null &` twice) for the loaded rows.
# usage: scripts/bench-spin.sh [MODELS] [N] [SPIN...]   (default: real 5 20 50 100 200)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
models=${1:-real}
n=${2:-5}
shift $(( $# < 2 ? $# : 2 ))
spins=("$@")
[ ${#spins[@]} -eq 0 ] && spins=(20 50 100 200)
case "$models" in
    real) robot_model=""; cutter_engine="" ;;
    cheap) robot_model="--model rigid"; cutter_engine="--engine analytic" ;;
    *) echo "bench-spin.sh: MODELS must be real or cheap, got $models" >&2; exit 2 ;;
esac
cd "$root"
cargo build -q --release -p robot-proc -p cutter-proc -p optimiser-proc
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for i in $(seq "$n"); do
    for s in "${spins[@]}"; do
        scripts/cosim.sh --no-build --out "$out/r" \
            --robot "target/release/robot-proc run $robot_model --spin-us $s" \
            --cutter "target/release/cutter-proc run $cutter_engine --spin-us $s" -- --quiet --until initial > /dev/null
        python3 -c "import json; r=json.load(open('$out/r/timings.json'))['runs'][0]; n=sum(1 for _ in open('$out/r/run_initial.csv'))-1; print('$s', r['wall_s']*1e6/n)"
    done
done > "$out/log"
python3 - "$out/log" <<'PY'
import statistics, sys
d = {}
for line in open(sys.argv[1]):
    k, v = line.split()
    d.setdefault(int(k), []).append(float(v))
print("spin (µs)  median µs/step  (min–max)")
for k in sorted(d):
    print("%-9d  %8.2f        (%.2f–%.2f)" % (k, statistics.median(d[k]), min(d[k]), max(d[k])))
PY
