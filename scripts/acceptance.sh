#!/usr/bin/env bash
# Acceptance of the paper's case (issues 6, 7 and 15): runs the main job on defaults and checks summary.json
# against the criteria of the issues; then the same job with the controller's gravity calibration at the first
# setpoint only (robot.gravity_compensation = "first_setpoint"), where the sag's drift along the path leaves an
# exit transient above the threshold, for the feedrate stage's criteria (issue 7): on defaults the compensated
# error stays below 50 um and the feedrate stage has nothing to do, which is checked as such.
# About 2 min in release; not part of `cargo test`.
# usage: scripts/acceptance.sh [OUT_DIR]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/results/acceptance}
"$root/scripts/cosim.sh" --out "$out/default" -- --quiet
job="$root/optimiser-proc/jobs/paper-case.toml"
mkdir -p "$out/first-setpoint"
sed 's/^\[robot\]$/[robot]\ngravity_compensation = "first_setpoint"/' "$job" > "$out/first-setpoint/job.toml"
"$root/scripts/cosim.sh" --no-build --job "$out/first-setpoint/job.toml" --out "$out/first-setpoint" -- --quiet
python3 - "$out" <<'PY'
import csv, json, sys
root = sys.argv[1]
def case(out, default):
    s = json.load(open(f"{out}/summary.json"))
    st, g = s["stages"], s["gains"]
    def steady(path):
        # |mean error vector| over the middle third of the cut: the steady-state deflection
        rows = list(csv.DictReader(open(path)))
        cut = [i for i, r in enumerate(rows) if r["in_cut"] == "1"]
        a, b = cut[0], cut[-1]
        mid = rows[a + (b - a) // 3 : a + 2 * (b - a) // 3]
        m = [sum(float(r[f"error_{k}_m"]) for r in mid) / len(mid) for k in "xyz"]
        return sum(v * v for v in m) ** 0.5
    ss0, ss1 = steady(f"{out}/run_initial.csv"), steady(f"{out}/run_compensated.csv")
    import glob
    its = [ss0] + [steady(p) for p in sorted(glob.glob(f"{out}/run_compensated_[0-9][0-9].csv"))]
    floor = 2e-6  # noise floor of the steady-state measure (dexel discretisation, residual vibration)
    monotone = all(b <= max(a, floor) for a, b in zip(its, its[1:]))
    checks = []
    if default:
        # issue 6 (compensation) and issue 15 (gravity apart, no troubled area) on the job as shipped
        gr = s.get("gravity") or {}
        checks += [
            ("compensation removes >= 85 % of the steady-state error", ss1 <= 0.15 * ss0, f"{ss0*1e6:.1f} -> {ss1*1e6:.1f} um"),
            ("mirroring converges monotonically on the steady-state error (down to a 2 um floor)", monotone,
             " -> ".join(f"{v*1e6:.1f}" for v in its) + " um"),
            ("gravity sag reported apart, compensated at every setpoint",
             gr.get("compensation") == "every_setpoint" and gr.get("left_in_error_um") == 0.0
             and gr.get("sag_um", [0, 0])[1] > 1000, f"{gr}"),
            ("compensated: every station below the threshold", st["compensated"]["share_below_threshold"] == 1.0,
             f'{st["compensated"]["share_below_threshold"]:.3f}, cord {st["compensated"]["cord_error_um"]:.1f} um'),
            ("feedrate stage: nothing to do (no troubled area)",
             s["statuses"]["optimised"]["status"] == "nothing to do", s["statuses"]["optimised"]["reason"]),
        ]
    else:
        # issue 7 (feedrate stage) where it has physical work: the first-setpoint calibration's exit transient
        checks += [
            ("compensated cord error (exit peak) above 50 um", st["compensated"]["cord_error_um"] > 50,
             f'{st["compensated"]["cord_error_um"]:.1f} um'),
            ("feedrate stage lowers the cord error vs compensated", (g["cord_vs_compensated"] or 0) > 0, f'{g["cord_vs_compensated"]}'),
            ("feedrate stage lowers the accumulated error vs compensated", (g["acc_vs_compensated"] or 0) > 0, f'{g["acc_vs_compensated"]}'),
            ("feedrate stage raises the share below the threshold",
             st["optimised"]["share_below_threshold"] > st["compensated"]["share_below_threshold"],
             f'{st["compensated"]["share_below_threshold"]:.3f} -> {st["optimised"]["share_below_threshold"]:.3f}'),
        ]
    import os
    g1 = sum(1 for l in open(f"{out}/corrected.nc") if l.startswith("G1 ")) if os.path.exists(f"{out}/corrected.nc") else 0
    nsp = sum(1 for _ in open(f"{out}/corrected_setpoints.csv")) if os.path.exists(f"{out}/corrected_setpoints.csv") else 0
    nrun = sum(1 for _ in open(f"{out}/run_optimised.csv"))
    checks.append(("corrected program exported (corrected.nc, a setpoint per step)", g1 > 10 and nsp == nrun,
                   f"{g1} G1 blocks, {nsp - 1} setpoints for {nrun - 1} steps"))
    label = "default" if default else "first_setpoint"
    return [(f"[{label}] {n}", p, d) for n, p, d in checks]
checks = case(f"{root}/default", True) + case(f"{root}/first-setpoint", False)
ok = True
for name, passed, detail in checks:
    print(f"{'PASS' if passed else 'FAIL'}  {name}: {detail}")
    ok &= passed
print(f"{sum(c[1] for c in checks)} passed, {sum(not c[1] for c in checks)} failed")
sys.exit(0 if ok else 1)
PY
