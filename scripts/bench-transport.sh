#!/usr/bin/env bash
# Transport benchmark: the same job (default the short test job, rigid robot + analytic cutter, so the models
# cost little and the transport dominates) over iceoryx2 between three processes and over crossbeam between
# three threads, alternated N times in one session; prints µs/step of each and the per-step overhead.
# usage: scripts/bench-transport.sh [JOB] [N]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
job=${1:-$root/tests/jobs/short.toml}
n=${2:-5}
cd "$root"
cargo build -q --release -p robot-proc -p cutter-proc -p optimiser-proc -p cosim-tests
out=$(mktemp -d)
for i in $(seq "$n"); do
    "$root/target/release/inproc-run" "$job" "$out/in" rigid analytic | sed 's/^/inproc   /'
    scripts/cosim.sh --no-build --job "$job" --out "$out/iox" \
        --robot "target/release/robot-proc run --model rigid" --cutter "target/release/cutter-proc run --engine analytic" \
        -- --quiet --until initial | grep "co-simulations" > /dev/null
    python3 -c "import json,sys; r=json.load(open('$out/iox/summary.json'))['runs'][0]; print('iceoryx2 run %.3f s' % r['wall_s'])"
done
rm -rf "$out"
