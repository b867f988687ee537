#!/usr/bin/env bash
# Transport benchmark: the same job (default the paper's case with the rigid robot and the analytic cutter, so
# the models cost little and the transport dominates) run N times, interleaving four variants in one session:
#   direct       robot and cutter called in turn in one thread, no transport (the compute floor);
#   inproc       three threads over crossbeam (same endpoint code, same wake-up protocol);
#   iceoryx2     three processes over iceoryx2 (the shipped set-up);
#   always-wake  iceoryx2 notifying the critical peer after every message even when it is not blocked
#                (VM_ALWAYS_WAKE=1), to measure what the sleep flags save.
# Prints each run, then the median µs/step of each variant and the overhead of the process boundary
# (iceoryx2 − inproc, and the ratio).
# usage: scripts/bench-transport.sh [JOB] [N]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
job=${1:-$root/optimiser-proc/jobs/paper-case.toml}
n=${2:-10}
cd "$root"
cargo build -q --release -p robot-proc -p cutter-proc -p optimiser-proc -p cosim-tests
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
log="$out/log"
iox() { # label, env value of VM_ALWAYS_WAKE
    VM_ALWAYS_WAKE=$2 scripts/cosim.sh --no-build --job "$job" --out "$out/iox" \
        --robot "target/release/robot-proc run --model rigid" --cutter "target/release/cutter-proc run --engine analytic" \
        -- --quiet --until initial > /dev/null
    python3 -c "import json; r=json.load(open('$out/iox/timings.json'))['runs'][0]; s=r['wall_s']; n=sum(1 for _ in open('$out/iox/run_initial.csv'))-1; print('$1 steps %d run %.3f s (%.2f µs/step)' % (n, s, s*1e6/n))"
}
for i in $(seq "$n"); do
    target/release/inproc-run "$job" "$out/in" rigid analytic direct | sed 's/^direct /direct /'
    target/release/inproc-run "$job" "$out/in" rigid analytic | sed 's/^inproc /inproc /'
    iox iceoryx2 0
    iox always-wake 1
done | tee "$log"
python3 - "$log" <<'PY'
import re, statistics, sys
runs = {}
for line in open(sys.argv[1]):
    m = re.match(r"(\S+) steps \d+ run [\d.]+ s \(([\d.]+) µs/step\)", line)
    if m:
        runs.setdefault(m.group(1), []).append(float(m.group(2)))
med = {k: statistics.median(v) for k, v in runs.items()}
print()
print("variant       median µs/step  (min–max, %d runs)" % len(runs["iceoryx2"]))
for k in ["direct", "inproc", "iceoryx2", "always-wake"]:
    print("%-12s  %6.2f          (%.2f–%.2f)" % (k, med[k], min(runs[k]), max(runs[k])))
print("process-boundary overhead (iceoryx2 − inproc): %.2f µs/step, ratio %.2f" % (med["iceoryx2"] - med["inproc"], med["iceoryx2"] / med["inproc"]))
print("total transport cost (iceoryx2 − direct):      %.2f µs/step" % (med["iceoryx2"] - med["direct"]))
print("steps/s of the three-process co-simulation:    %.0f" % (1e6 / med["iceoryx2"]))
PY
