#!/usr/bin/env bash
# One process set against several (`scripts/cosim.sh --jobs N`) on one job (default: the paper's case), release
# binaries: N whole workflows of each variant, alternating, then for each the median workflow wall, the median
# initial co-simulation of the --jobs 1 runs (the issue's "one co-simulation") and their ratio, and whether the
# stages are the same as with one set (BENCHMARKS.md, "Several process sets").
#
# usage: scripts/bench-sets.sh [JOB] [N] [JOBS...]     (default: paper case, 3, "1 2"; builds nothing: run
#                                                        `cargo build --release` first)
set -eu
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
job=${1:-$root/optimiser-proc/jobs/paper-case.toml}
n=${2:-3}
shift $(( $# < 2 ? $# : 2 ))
variants=("$@")
[ ${#variants[@]} -eq 0 ] && variants=(1 2)
work=$(mktemp -d /tmp/bench-sets.XXXXXX)
trap 'rm -rf "$work"' EXIT
bin=$root/target/release
for i in $(seq "$n"); do
    for j in "${variants[@]}"; do
        COSIM_BIN_DIR=$bin "$root/scripts/cosim.sh" --no-build --jobs "$j" --job "$job" --out "$work/j$j-$i" \
            -- --quiet >/dev/null 2>&1
    done
done
python3 - "$work" "$n" "${variants[@]}" <<'P'
import json, statistics, sys
work, n, variants = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
def load(j, i, f):
    return json.load(open(f"{work}/j{j}-{i}/{f}"))
one = statistics.median(load(variants[0], i, "timings.json")["runs"][0]["wall_s"] for i in range(1, n + 1))
ref = load(variants[0], 1, "summary.json")["stages"]
for j in variants:
    walls = [load(j, i, "timings.json")["wall_s"] for i in range(1, n + 1)]
    same = all(load(j, i, "summary.json")["stages"] == ref for i in range(1, n + 1))
    runs = load(j, 1, "summary.json")["co_simulations"]
    w = statistics.median(walls)
    print(f"--jobs {j}: co-simulations {runs}, workflow {w:.2f} s (runs: {', '.join(f'{x:.2f}' for x in walls)}), "
          f"one co-simulation ({variants[0]} set) {one:.2f} s, ratio {w / one:.2f}, stages as --jobs {variants[0]}: {same}")
P
