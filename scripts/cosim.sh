#!/usr/bin/env bash
# Launch one co-simulation process set: robot-proc, cutter-proc and optimiser-proc with a fresh service
# prefix and one job file.
#
# usage: scripts/cosim.sh [--job FILE] [--out DIR] [--robot CMD] [--cutter CMD] [--prefix P] [--check]
#                         [--debug] [--no-build] [--deadline-s S] [--jobs N] [-- EXTRA OPTIMISER ARGS]
#
#   --job FILE     job file (default: optimiser-proc/jobs/paper-case.toml, the paper's case)
#   --out DIR      results folder (default: results)
#   --robot CMD    robot program speaking the protocol (default: "robot-proc run"); the launcher appends
#                  "--job FILE --prefix P"
#   --cutter CMD   cutter program, same convention (default: "cutter-proc run")
#   --prefix P     service prefix, 1–48 of A-Z a-z 0-9 - (default: a fresh unique one)
#   --check        check the job with the whole set and run nothing: the optimiser its file and trajectory,
#                  the robot its reach, the cutter the tool's engagement with the stock (exit 2 if refused)
#   --jobs N       process sets, 1–16 (default 1): the set of prefix P and N − 1 helper sets (prefixes P-2 … P-N,
#                  robot and cutter each) on which the optimiser tries several line-search steps at once; the
#                  results are the same for every N, only the wall time differs
#   --debug        use the debug build instead of release
#   --no-build     do not run cargo build
#   (env COSIM_BIN_DIR: folder of the binaries, default target/<profile>)
#
# Exit code: the root cause's — 0 when all three succeed; 2 for bad input whoever finds it (a launcher option,
# the job, a process's own check, a prefix already in use); 1 for a failed run or a dead or stalled peer (a peer
# killed by a signal included); 130 on Ctrl-C. The optimiser's code is preferred (it names the root cause), else
# the first failure's. Whatever happens, no shared memory of the prefix is left behind.
set -u
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
job="$root/optimiser-proc/jobs/paper-case.toml"
out="results"
robot_cmd=""
cutter_cmd=""
prefix=""
profile=release
build=1
check=0
deadline=5
jobs=1
extra=()
while [ $# -gt 0 ]; do
    case "$1" in
        --job|--out|--robot|--cutter|--prefix|--deadline-s|--jobs)
            if [ $# -lt 2 ]; then echo "cosim.sh: $1 needs a value (see --help)" >&2; exit 2; fi ;;
    esac
    case "$1" in
        --job) job="$2"; shift 2 ;;
        --out) out="$2"; shift 2 ;;
        --robot) robot_cmd="$2"; shift 2 ;;
        --cutter) cutter_cmd="$2"; shift 2 ;;
        --prefix) prefix="$2"; shift 2 ;;
        --deadline-s) deadline="$2"; shift 2 ;;
        --jobs) jobs="$2"; shift 2 ;;
        --debug) profile=debug; shift ;;
        --check) check=1; shift ;;
        --no-build) build=0; shift ;;
        --) shift; extra=("$@"); break ;;
        -h|--help) sed -n '2,26p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "cosim.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
    esac
done
if [ -d "$job" ]; then echo "cosim.sh: job file $job is a directory" >&2; exit 2; fi
if [ ! -f "$job" ]; then echo "cosim.sh: job file $job not found" >&2; exit 2; fi
# The prefix names shared-memory files that the cleanup below deletes by pattern: refuse anything but the
# characters the binaries accept (no '_', which ends the file prefix, so one prefix never matches another's files).
if [ -n "$prefix" ] && ! [[ "$prefix" =~ ^[A-Za-z0-9-]{1,48}$ ]]; then
    echo "cosim.sh: --prefix \"$prefix\": allowed 1 to 48 characters A-Z a-z 0-9 -" >&2; exit 2
fi
if ! [[ "$jobs" =~ ^[0-9]{1,2}$ ]] || [ "$jobs" -lt 1 ] || [ "$jobs" -gt 16 ]; then
    echo "cosim.sh: --jobs \"$jobs\": allowed 1 to 16 process sets" >&2; exit 2
fi
if [ -n "$prefix" ] && [ "$jobs" -gt 1 ] && [ "${#prefix}" -gt $((48 - 1 - ${#jobs})) ]; then
    echo "cosim.sh: --prefix \"$prefix\": with --jobs $jobs at most $((48 - 1 - ${#jobs})) characters (the helper sets' prefixes add -$jobs)" >&2; exit 2
fi
case "$deadline" in
    ''|*[!0-9.]*) echo "cosim.sh: --deadline-s \"$deadline\": allowed a positive number of seconds" >&2; exit 2 ;;
esac

if [ "$build" = 1 ]; then
    flag=(); [ "$profile" = release ] && flag=(--release)
    (cd "$root" && cargo build -q "${flag[@]}" -p robot-proc -p cutter-proc -p optimiser-proc) || {
        echo "cosim.sh: build failed" >&2; exit 1; }
fi
bin="${COSIM_BIN_DIR:-${CARGO_TARGET_DIR:-$root/target}/$profile}"
[ -z "$prefix" ] && prefix="vm$$x$(date +%s%N | tail -c 10)"
# The prefixes of the process sets: P, then P-2 … P-N for the helper sets (`--jobs N`; `--check` checks with one).
[ "$check" = 1 ] && jobs=1
prefixes=("$prefix")
for ((k = 2; k <= jobs; k++)); do prefixes+=("$prefix-$k"); done
[ -z "$robot_cmd" ] && robot_cmd="$bin/robot-proc run --deadline-s $deadline"
[ -z "$cutter_cmd" ] && cutter_cmd="$bin/cutter-proc run --deadline-s $deadline"
read -r -a robot_argv <<< "$robot_cmd"
read -r -a cutter_argv <<< "$cutter_cmd"

# The job file (schema, ranges, program, trajectory) is checked once, here, before any process starts: a bad
# one is reported once, not by each of the three processes that read it.
"$bin/optimiser-proc" validate --job "$job"
code=$?
if [ "$code" -ne 0 ]; then
    [ "$code" -eq 2 ] && exit 2
    echo "cosim.sh: cannot check the job with $bin/optimiser-proc (exit code $code)" >&2; exit 1
fi

cleanup() {
    # Dead nodes of each prefix are cleaned; the files are removed only when no live node is left (exit 0): a
    # live one belongs to a running set that must not lose its shared memory.
    local p
    for p in "${prefixes[@]}"; do
        if "$bin/robot-proc" cleanup --prefix "$p" > /dev/null 2>&1; then
            # Anything left now belongs to processes of this set that are all gone.
            rm -rf /dev/shm/iox2_vm_"${p}"_* 2> /dev/null
            find /tmp/iceoryx2 -name "iox2_vm_${p}_*" -exec rm -rf {} + 2> /dev/null
        fi
    done
    [ -n "${lock:-}" ] && rm -f "$lock"
}

# One process set per prefix: a second launch with the prefix of a running set is refused before anything
# starts (a second set would break the first). The lock is held by this launcher and inherited by its children,
# so it is released when the whole set is gone (also after kill -9); the node probe also catches a set started
# without this launcher, and cleans what a dead set left.
lock=""
if command -v flock > /dev/null 2>&1; then
    lockfile="${TMPDIR:-/tmp}/cosim-${prefix}.lock"
    if exec 9> "$lockfile"; then
        if ! flock -n 9; then
            echo "cosim.sh: prefix $prefix is in use by a running process set (launcher lock $lockfile held)" >&2
            exit 2
        fi
        lock="$lockfile"
    fi
fi
for p in "${prefixes[@]}"; do
    probe=$("$bin/robot-proc" cleanup --prefix "$p" 2>&1 > /dev/null)
    if [ $? -eq 2 ]; then
        echo "cosim.sh: ${probe#robot-proc: error: }" >&2
        [ -n "$lock" ] && rm -f "$lock"
        exit 2
    fi
done

declare -A name_of
pids=()
filters=()
opt_pid=""
start() { # name argv...
    local name="$1"; shift
    # Each process's stderr goes through its own line-buffered filter that prefixes its name: lines of
    # different processes never interleave within a line, and each says where it comes from.
    local fd
    # (The filter ignores SIGINT/SIGTERM: it must outlive its process, which still reports after a Ctrl-C.)
    exec {fd}> >(trap '' INT TERM; exec sed -u "s/^/$(printf '%-9s' "$name")| /" >&2 9>&-)
    filters+=("$!")
    "$@" 2>&"$fd" &
    local pid=$!
    exec {fd}>&-
    pids+=("$pid")
    name_of[$pid]="$name"
    [ "$name" = optimiser ] && opt_pid=$pid
}

interrupted=0
robot_export=""
on_signal() {
    interrupted=1
    for p in "${pids[@]}"; do kill -INT "$p" 2> /dev/null; done
    [ -n "$robot_export" ] && kill -INT "$robot_export" 2> /dev/null
}
trap on_signal INT TERM

# The launcher's own outputs of a previous run (the part, the robot program) never outlive it.
if [ "$check" = 0 ]; then
    rm -f "$out/part.stl" "$out/final_forces.csv" "$out/robot/joints.csv" "$out/robot/corrected.val3" "$out/robot/corrected.mod"
    for st in initial compensated optimised; do rm -f "$out/part_$st.stl" "$out/forces_$st.csv"; done
    rmdir "$out/robot" 2> /dev/null
fi
# Adds the files (paths relative to the results folder) that exist to the run's manifest.json, written by the
# optimiser as {"files": [ ... ]} one name per line, so that the manifest lists everything this run wrote.
add_to_manifest() {
    local m="$out/manifest.json" names="" f
    [ -f "$m" ] || return 0
    for f in "$@"; do [ -e "$out/$f" ] && names="$names $f"; done
    [ -n "$names" ] || return 0
    awk -v names="$names" '
        { line[NR] = $0 }
        END {
            close_at = 0
            for (i = NR; i > 0; i--) if (line[i] ~ /^[ \t]*\][ \t]*$/) { close_at = i; break }
            if (close_at == 0) { for (i = 1; i <= NR; i++) print line[i]; exit }
            n = split(names, add, " ")
            for (i = 1; i < close_at; i++) {
                l = line[i]
                if (i == close_at - 1 && l !~ /\[[ \t]*$/) l = l ","
                print l
            }
            for (k = 1; k <= n; k++) printf "    \"%s\"%s\n", add[k], (k < n ? "," : "")
            for (i = close_at; i <= NR; i++) print line[i]
        }' "$m" > "$m.tmp" && mv "$m.tmp" "$m"
}
start robot "${robot_argv[@]}" --job "$job" --prefix "$prefix"
start cutter "${cutter_argv[@]}" --job "$job" --prefix "$prefix"
for ((k = 2; k <= jobs; k++)); do
    start "robot-$k" "${robot_argv[@]}" --job "$job" --prefix "$prefix-$k"
    start "cutter-$k" "${cutter_argv[@]}" --job "$job" --prefix "$prefix-$k"
done
if [ "$check" = 1 ]; then
    start optimiser "$bin/optimiser-proc" check --job "$job" --prefix "$prefix" --deadline-s "$deadline" "${extra[@]}"
else
    start optimiser "$bin/optimiser-proc" run --job "$job" --prefix "$prefix" --out "$out" --deadline-s "$deadline" --jobs "$jobs" "${extra[@]}"
fi

# The others are told through the abort channel and exit within milliseconds; one that had not joined yet (still
# in its handshake), or one still there after the optimiser's end (stopped or stuck before the shutdown), is
# stopped after a short grace period, and one that ignores SIGTERM (stopped, or stuck in a computation) is killed
# after a second one.
killer=""
start_killer() {
    [ -n "$killer" ] && return
    ( sleep 2; for p in "${pids[@]}"; do kill -TERM "$p" 2> /dev/null; done
      sleep 3; for p in "${pids[@]}"; do kill -KILL "$p" 2> /dev/null; done ) 9>&- &
    killer=$!
}

first_fail=0
opt_code=""
declare -A live
for p in "${pids[@]}"; do live[$p]=1; done
while [ "${#live[@]}" -gt 0 ]; do
    finished=""
    wait -n -p finished "${!live[@]}"
    code=$?
    if [ -z "${finished:-}" ]; then
        # A trapped signal interrupted wait: keep waiting for the children to exit.
        continue
    fi
    unset "live[$finished]"
    [ "$finished" = "$opt_pid" ] && opt_code=$code
    if [ "$code" -ne 0 ] && [ "$first_fail" -eq 0 ]; then
        first_fail=$code
        if [ "$opt_code" = 0 ] && [ "$code" -gt 128 ]; then
            echo "cosim.sh: ${name_of[$finished]} did not exit after the optimiser's end (stalled): stopped with signal $((code - 128))" >&2
        elif [ "$code" -gt 128 ] && [ "$code" -ne 130 ]; then
            echo "cosim.sh: ${name_of[$finished]} was killed by signal $((code - 128))" >&2
        else
            echo "cosim.sh: ${name_of[$finished]} exited with code $code" >&2
        fi
        start_killer
    fi
    # The peers end with the optimiser (its shutdown, or its abort): one that does not is stalled.
    [ "$finished" = "$opt_pid" ] && [ "${#live[@]}" -gt 0 ] && start_killer
done
[ -n "$killer" ] && kill "$killer" 2> /dev/null
cleanup
# The exit code names the root cause: the optimiser's when it gave one (1 run failed, 2 bad input, 130
# interrupted: it hears every peer's reason), else the first failure's, a signal (kill -9) counting as a failed run.
# (An optimiser stopped by the launcher's own SIGTERM, after another process failed — a helper set's peer, which
# the optimiser only hears of at its next run — is not the root cause.)
if [ "$opt_code" = 130 ] && [ "$interrupted" = 0 ] && [ -n "$killer" ] && [ "$first_fail" -ne 0 ] && [ "$first_fail" -ne 130 ]; then
    opt_code=""
fi
case "$opt_code" in
    1|2|130) status=$opt_code ;;
    *) case "$first_fail" in
           0|1|2|130) status=$first_fail ;;
           *) status=1 ;;
       esac ;;
esac
if [ "$interrupted" = 1 ] && [ "$status" -eq 0 ]; then status=130; fi
# The robot programs of the corrected trajectory (robot/joints.csv, robot/corrected.val3, robot/corrected.mod; README
# "A robot program"), written beside the part's cut below (each process takes one core).
if [ "$check" = 0 ] && [ "$status" -eq 0 ] && [ -f "$out/corrected_setpoints.csv" ]; then
    "$bin/robot-proc" export --job "$job" --setpoints "$out/corrected_setpoints.csv" --out "$out/robot" &
    robot_export=$!
fi
# The machined part: the final stage's stock, cut again by the dexel engine along that stage's actual TCP states
# (final_tcp.csv), written as a closed, manifold binary STL in mm in the job's program frame (part.stl, with the
# forces of that cut in final_forces.csv).
if [ "$check" = 0 ] && [ "$status" -eq 0 ] && [ -f "$out/final_tcp.csv" ]; then
    "$bin/cutter-proc" standalone --engine dexel --job "$job" --poses "$out/final_tcp.csv" \
        --out "$out/final_forces.csv" --stl "$out/part.stl" 2> >(sed -u "s/^/part     | /" >&2) || {
        echo "cosim.sh: the machined part (part.stl) could not be written" >&2; status=1; }
fi
# The part of each stage, when the optimiser kept the stages' TCP states (`-- --stage-parts`: tcp_<stage>.csv).
stage_parts=()
for st in initial compensated optimised; do
    if [ "$check" = 0 ] && [ "$status" -eq 0 ] && [ -f "$out/tcp_$st.csv" ]; then
        "$bin/cutter-proc" standalone --engine dexel --job "$job" --poses "$out/tcp_$st.csv" \
            --out "$out/forces_$st.csv" --stl "$out/part_$st.stl" 2> >(sed -u "s/^/part     | /" >&2) || {
            echo "cosim.sh: the part of stage $st (part_$st.stl) could not be written" >&2; status=1; }
        stage_parts+=("part_$st.stl" "forces_$st.csv")
    fi
done
if [ -n "$robot_export" ]; then
    wait "$robot_export" || echo "cosim.sh: warning: no robot program (robot/)" >&2
fi
[ "$check" = 0 ] && add_to_manifest part.stl final_forces.csv robot/joints.csv robot/corrected.val3 robot/corrected.mod "${stage_parts[@]}"
# The filters end when their process's stderr closes: let them flush before returning.
for f in "${filters[@]}"; do wait "$f" 2> /dev/null; done
exit "$status"
