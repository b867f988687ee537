#!/usr/bin/env python3
"""Synthetic long program: N minutes of shoulder milling as a CAM post writes it, and its job file.

usage: scripts/gen-long-program.py [--minutes M] [--out PATH] [options]   (see --help)

Writes PATH.nc (ISO 6983, the subset the job reader takes: header, T1 M6, S M3, G54, M8, G43 H1, rapids between
passes, M9, M5, M30) and PATH.toml (the paper's cutting data, tool and robot; the stock and the program placed
where the TX200 reaches every pass with the tool axis vertical). Each pass is the paper's cut (Dambly et al.,
Table 1): a one-way shoulder pass along +x at half immersion (ae = 5 mm, ap = 2 mm, the D10 two-flute mill at
11 250 rpm and F2250 = 37.5 mm/s), the passes stepping over by ae across a wide block, so every pass cuts fresh
material on the same side of the tool (down-milling, as the paper's pass) and the layer stays within the
cutter's sliced band. Between passes: retract to the clearance height, rapid back along x, rapid down to 1 mm
above the top, plunge in the air at the plunge feed, as Fusion 360's "one way" strategy posts it.

The cutting time is the time in material at the programmed feed: passes x pass length / feed. The number of
passes is the smallest that keeps each pass within --max-pass-mm; the pass length (the block's length) is then
the cutting length over the passes, so the program cuts for M minutes (to the 0.001 mm of the coordinates). The
whole program also holds the feed moves in the air before and after the block, the plunges and the rapids.

Exit code: 0 written; 2 bad option (named, with the allowed range).
"""

import argparse
import math
import os
import sys

# The paper's case (optimiser-proc/jobs/paper-case.toml): placement of the robot, the tool and the block's top.
TOOL_DIAMETER_MM = 10.0
STOCK_HEIGHT_MM = 22.0  # the paper's block: 22 mm tall, its top 2 mm above the tool tip
APPROACH_MM = 15.0  # feed moves in the air before and after the block (tool radius + 10 mm)
CLEARANCE_MM = 5.0  # retract height above the block's top (rapids between passes)
PLUNGE_START_MM = 1.0  # rapid down to this height above the top, then the plunge at the plunge feed
MARGIN_MM = 15.0  # material left beyond the last pass (its ae stays 5 mm)
SPINDLE_RPM = 11250.0  # Table 1
FLUTES = 2


def fail(msg):
    print(f"gen-long-program.py: {msg}", file=sys.stderr)
    sys.exit(2)


def num(v):
    """A coordinate as a Fusion 360 post writes it: 3 decimals, trailing zeros dropped (X-15., Y-2.5)."""
    s = f"{v:.3f}".rstrip("0")
    return "0." if s in ("-0.", "0.") else s


def txt(v):
    """A number in a comment: as short as it reads (10, 0.2, 394.737)."""
    return f"{round(v, 3):g}"


def options(a):
    """The generator's options that made this program (its comment header names them)."""
    return (
        f"--minutes {txt(a.minutes)} --max-pass-mm {txt(a.max_pass_mm)} --stepover-mm {txt(a.stepover_mm)}"
        f" --depth-mm {txt(a.depth_mm)} --feed-mm-min {txt(a.feed_mm_min)} --plunge-mm-min {txt(a.plunge_mm_min)}"
        f" --rapid-mm-s {txt(a.rapid_mm_s)} --origin-mm {','.join(txt(v) for v in a.origin)}"
    )


def positive(name, v, hi):
    if not (math.isfinite(v) and 0 < v <= hi):
        fail(f"--{name} {txt(v) if math.isfinite(v) else v}: allowed (0, {txt(hi)}]")
    return v


def triple(name, text):
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        v = []
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        fail(f"--{name} {text!r}: allowed three numbers x,y,z (mm)")
    return v


def parse_args(argv):
    p = argparse.ArgumentParser(
        prog="scripts/gen-long-program.py",
        description="Synthetic long program (N minutes of shoulder passes) and its job file.",
    )
    p.add_argument("--minutes", type=float, default=10.0, help="cutting time in material (min), default 10")
    p.add_argument("--out", default="long-program", help="PATH of PATH.nc and PATH.toml (default long-program)")
    p.add_argument("--max-pass-mm", type=float, default=400.0, help="longest pass in material (mm), default 400")
    p.add_argument("--stepover-mm", type=float, default=5.0, help="radial depth ae (mm), default 5 (half immersion)")
    p.add_argument("--depth-mm", type=float, default=2.0, help="axial depth ap (mm), default 2")
    p.add_argument("--feed-mm-min", type=float, default=2250.0, help="cutting feed F (mm/min), default 2250")
    p.add_argument("--plunge-mm-min", type=float, default=300.0, help="plunge feed (mm/min), default 300")
    p.add_argument("--rapid-mm-s", type=float, default=100.0, help="rapid speed along the path (mm/s), default 100")
    p.add_argument(
        "--origin-mm",
        default="1300,90,306.07",
        help="program origin in the world (mm): the block's x min, its +y face and its top; default 1300,90,306.07",
    )
    p.add_argument("--program-number", type=int, default=2001, help="O number, default 2001")
    a = p.parse_args(argv)
    positive("minutes", a.minutes, 600.0)
    positive("max-pass-mm", a.max_pass_mm, 2000.0)
    if not (math.isfinite(a.stepover_mm) and 0 < a.stepover_mm <= TOOL_DIAMETER_MM):
        fail(f"--stepover-mm {a.stepover_mm:g}: allowed (0, {TOOL_DIAMETER_MM:g}] (the tool's diameter)")
    if not (math.isfinite(a.depth_mm) and 0 < a.depth_mm <= 2.0):
        fail(f"--depth-mm {a.depth_mm:g}: allowed (0, 2] (the job slices 2.5 mm above the tip)")
    positive("feed-mm-min", a.feed_mm_min, 60000.0)
    positive("plunge-mm-min", a.plunge_mm_min, 60000.0)
    positive("rapid-mm-s", a.rapid_mm_s, 2000.0)
    a.origin = triple("origin-mm", a.origin_mm)
    if not (1 <= a.program_number <= 9999):
        fail(f"--program-number {a.program_number}: allowed 1..9999")
    if os.path.isdir(a.out):
        fail(f"--out {a.out}: a folder; give a path without extension (PATH.nc and PATH.toml are written)")
    return a


def layout(a):
    """(passes, pass length in material mm, block width mm) for a.minutes of cutting."""
    cut_mm = a.minutes * a.feed_mm_min
    passes = max(1, math.ceil(cut_mm / a.max_pass_mm - 1e-9))
    length = round(cut_mm / passes, 3)
    width = round(passes * a.stepover_mm + MARGIN_MM, 3)
    return passes, length, width


def program(a, passes, length, width):
    """The G-code text."""
    r = TOOL_DIAMETER_MM / 2.0
    x0, x1 = -APPROACH_MM, length + APPROACH_MM
    # Tool centre of pass k: the block's face after k passes lies at y = -k·ae; the centre r - ae inside it.
    ys = [-(k * a.stepover_mm) + (r - a.stepover_mm) for k in range(passes)]
    feed, plunge = num(a.feed_mm_min), num(a.plunge_mm_min)
    air_s = passes * (2 * APPROACH_MM / a.feed_mm_min * 60 + (PLUNGE_START_MM + a.depth_mm) / a.plunge_mm_min * 60)
    rapid_mm = passes * (CLEARANCE_MM + a.depth_mm) + (passes - 1) * (
        (x1 - x0) + a.stepover_mm + CLEARANCE_MM - PLUNGE_START_MM
    )
    total_min = a.minutes + (air_s + rapid_mm / a.rapid_mm_s) / 60
    lines = [
        "%",
        f"O{a.program_number} (SYNTHETIC LONG PROGRAM - {txt(a.minutes)} MIN OF SHOULDER PASSES)",
        f"(T1  D={num(TOOL_DIAMETER_MM)} CR=0. - ZMIN=-{num(a.depth_mm)} - FLAT END MILL)",
        f"(scripts/gen-long-program.py {options(a)})",
        f"({passes} one-way passes x {txt(length)} mm in material at F{txt(a.feed_mm_min)} = {txt(a.minutes)} min of"
        f" cutting, ae {txt(a.stepover_mm)} ap {txt(a.depth_mm)})",
        f"(whole program about {total_min:.2f} min with the air moves and the rapids, without the ramps)",
        "(program frame: x along the block from its x min, y = 0 on its +y face, z = 0 on its top)",
    ]
    n = [5]

    def block(text):
        n[0] += 5
        lines.append(f"N{n[0]} {text}")

    block("G90 G94 G17")
    block("G21")
    block("G28 G91 Z0.")
    block("G90")
    lines.append("")
    lines.append(f"(SHOULDER1 - {passes} PASSES, ONE WAY)")
    block("T1 M6")
    block(f"S{txt(SPINDLE_RPM)} M3")
    block("G54")
    block("M8")
    for k, y in enumerate(ys):
        if k == 0:
            block(f"G0 X{num(x0)} Y{num(y)}")
            block(f"G43 Z{num(3 * CLEARANCE_MM)} H1")
        else:
            block(f"G0 X{num(x0)} Y{num(y)}")
        block(f"G0 Z{num(PLUNGE_START_MM)}")
        block(f"G1 Z{num(-a.depth_mm)} F{plunge}")
        block(f"G1 X{num(x1)} F{feed}")
        block(f"G0 Z{num(CLEARANCE_MM)}")
    block(f"G0 Z{num(3 * CLEARANCE_MM)}")
    block("M9")
    block("G28 G91 Z0.")
    block("G90")
    block("M5")
    block("M30")
    lines.append("%")
    return "\n".join(lines) + "\n"


def job(a, nc_name, passes, length, width):
    """The job file's text (the paper's case settings; the block and the program placed by a.origin)."""
    ox, oy, oz = a.origin
    lo = [ox, oy - width, oz - STOCK_HEIGHT_MM]
    hi = [ox + length, oy, oz]
    f = lambda v: repr(round(v, 6))
    return f"""# Synthetic long program: {passes} one-way shoulder passes of {txt(length)} mm at half immersion across a
# {txt(length)} x {txt(width)} mm block, {txt(a.minutes)} min of cutting. Written by (regenerate rather than edit):
# scripts/gen-long-program.py {options(a)}
# The paper's case (Dambly et al., Table 1) for the tool, the cutting data and the robot; values
# marked "estimate" are not in the paper (docs/case-data.md).

[simulation]
dt_s = 1e-4                       # Table 1

[tool]
diameter_mm = 10.0                # Table 1
pitch_deg = [170.0, 190.0]        # Table 1 (variable pitch)
helix_deg = 30.0                  # Table 1
flute_length_mm = 25.0            # estimate (typical D10 end mill)

[cutting]
spindle_speed_rpm = {f(SPINDLE_RPM)}       # Table 1
feed_per_tooth_mm = {f(a.feed_mm_min / (SPINDLE_RPM * FLUTES))}           # the program's F over 2 flutes at S (the feed of its passes)
axial_slices = 16                 # Table 1
sliced_height_mm = 2.5            # slices cover ap = 2 mm plus margin for the tool's deflection
shear_coefficients_mpa = [733.5, 346.5, 127.9]   # Table 1 (Ktc, Krc, Kac)
edge_coefficients_n_per_mm = [13.0, 10.0, 2.8]   # other published Al6082-T6 calibration (Kte, Kre, Kae)

[stock]
# {txt(length)} mm long (x), {txt(width)} mm wide (y), the paper block's 22 mm tall; its top at the program's Z0.
min_mm = [{f(lo[0])}, {f(lo[1])}, {f(lo[2])}]
max_mm = [{f(hi[0])}, {f(hi[1])}, {f(hi[2])}]

[robot]
base_position_mm = [0.0, 0.0, 0.0]
base_rpy_deg = [0.0, 0.0, 0.0]
tool_offset_mm = [0.0, 0.0, 250.0]                          # estimate: spindle + tool stick-out
reference_configuration_deg = [0.0, 45.0, 90.0, 0.0, 45.0, 0.0]  # natural milling posture, tool axis vertical

[path]
program = "{nc_name}"
program_origin_mm = [{f(ox)}, {f(oy)}, {f(oz)}]    # program frame origin in the world: block x min, +y face, top
program_rpy_deg = [0.0, 0.0, 0.0]             # program axes parallel to the world's
tool_axis = [0.0, 0.0, -1.0]      # TCP +z (spindle -> tip) points down
rapid_speed_mm_s = {f(a.rapid_mm_s)}          # G0 along the path (the profile stops at both ends of every rapid)
"""


def main(argv):
    a = parse_args(argv)
    passes, length, width = layout(a)
    nc_path, job_path = a.out + ".nc", a.out + ".toml"
    try:
        with open(nc_path, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(program(a, passes, length, width))
        with open(job_path, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(job(a, os.path.basename(nc_path), passes, length, width))
    except OSError as e:
        fail(f"cannot write {e.filename}: {e.strerror}")
    print(f"{job_path}: {passes} passes x {txt(length)} mm, {txt(a.minutes)} min of cutting ({nc_path})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
