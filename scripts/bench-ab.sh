#!/usr/bin/env bash
# A/B of two builds over iceoryx2: the paper case's initial run with the rigid robot and the analytic cutter
# (the transport dominates), the two builds interleaved N times; prints µs/step per run and the medians.
# usage: scripts/bench-ab.sh OLD_TREE OLD_BIN_DIR NEW_TREE NEW_BIN_DIR [N]
#   e.g. git worktree add /tmp/old <rev> && (cd /tmp/old && CARGO_TARGET_DIR=/tmp/old-target cargo build --release)
#        scripts/bench-ab.sh /tmp/old /tmp/old-target/release . target/release 8
set -euo pipefail
[ $# -ge 4 ] || { sed -n 2,6p "$0"; exit 2; }
old_tree=$1; old_bin=$2; new_tree=$3; new_bin=$4; n=${5:-8}
job=$(cd "$(dirname "$0")/.." && pwd)/optimiser-proc/jobs/paper-case.toml
log=$(mktemp)
run() { # label tree bindir
  out=$(mktemp -d)
  COSIM_BIN_DIR=$3 bash $2/scripts/cosim.sh --no-build --job $job --out $out \
    --robot "$3/robot-proc run --model rigid" --cutter "$3/cutter-proc run --engine analytic" -- --quiet --until initial > /dev/null 2>&1
  # The wall times are in timings.json (in summary.json for builds before it existed).
  python3 -c "import json, os; f='$out/timings.json'; f=f if os.path.exists(f) else '$out/summary.json'; r=json.load(open(f))['runs'][0]; s=r['wall_s']; n=sum(1 for _ in open('$out/run_initial.csv'))-1; print('$1 %.2f' % (s*1e6/n))"
  rm -rf $out
}
for i in $(seq "$n"); do
  run old "$old_tree" "$old_bin"
  run new "$new_tree" "$new_bin"
done | tee "$log"
python3 - "$log" <<'PY'
import statistics, sys
d = {}
for line in open(sys.argv[1]):
    k, v = line.split()
    d.setdefault(k, []).append(float(v))
m = {k: statistics.median(v) for k, v in d.items()}
print("median µs/step: old %.2f, new %.2f, ratio new/old %.2f" % (m["old"], m["new"], m["new"] / m["old"]))
PY
rm -f "$log"
