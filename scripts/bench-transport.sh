#!/usr/bin/env bash
# Transport benchmark: the same job (default the short test job, rigid robot + analytic cutter, so the models
# cost little and the transport dominates) over iceoryx2 between three processes and over crossbeam between
# three threads, alternated N times in one session; prints µs/step of each. "always-wake" notifies the peer
# after every message even when it is not blocked (VM_ALWAYS_WAKE=1), to measure the sleep-flag saving.
# usage: scripts/bench-transport.sh [JOB] [N]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
job=${1:-$root/tests/jobs/short.toml}
n=${2:-5}
cd "$root"
cargo build -q --release -p robot-proc -p cutter-proc -p optimiser-proc -p cosim-tests
out=$(mktemp -d)
iox() { # label, env value of VM_ALWAYS_WAKE
    VM_ALWAYS_WAKE=$2 scripts/cosim.sh --no-build --job "$job" --out "$out/iox" \
        --robot "target/release/robot-proc run --model rigid" --cutter "target/release/cutter-proc run --engine analytic" \
        -- --quiet --until initial > /dev/null
    python3 -c "import json; r=json.load(open('$out/iox/summary.json'))['runs'][0]; s=r['wall_s']; print('$1 run %.3f s (%.2f µs/step)' % (s, s*1e6/sum(1 for _ in open('$out/iox/run_initial.csv'))))"
}
for i in $(seq "$n"); do
    "$root/target/release/inproc-run" "$job" "$out/in" rigid analytic | sed 's/^/inproc         /'
    iox "iceoryx2       " 0
    iox "iceoryx2 always-wake" 1
done
rm -rf "$out"
