"""The batch file of scripts/batch.sh: a TOML list of runs, read and checked whole before anything runs, and the
derived job of each run (the job file with the batch's job-key overrides, its program and STL beside it).

    [batch]                      # optional: the batch folder, and defaults for every run (any run key)
    out = "batch-results"        # relative to this file's folder (default: batch-<file stem> in the current one)
    until = "compensated"

    [[run]]                      # one run
    name = "paper-mirror"        # its folder and index name (default run-<index>)
    job = "optimiser-proc/jobs/paper-case.toml"     # relative to this file's folder
    compensation = "mirror"
    set = { "cutting.feed_per_tooth_mm" = 0.08 }    # job keys, written into the run's copy of the job

    [[sweep]]                    # job x parameter values: one run per combination (the last key varies fastest)
    name = "feed"                # runs feed-0, feed-1, ...
    job = "optimiser-proc/jobs/paper-case.toml"
    [sweep.vary]
    "cutting.feed_per_tooth_mm" = [0.05, 0.1]       # a job key (section.key) ...
    compensation = ["ilc", "mirror"]                # ... or a run key

Run keys: name, job, out (the run's results folder, default <batch folder>/<name>), model_file (robot-proc
--model-file), set (job keys), args (further optimiser-proc run arguments), and the optimiser's options until,
compensation, record_every, windows_ms, feed_bounds, max_evaluations, cycle_time_weight (as `optimiser-proc run`
takes them: see its --help). Runs are numbered in the order of the file (a sweep's runs in place). Errors are
located: `batch.toml:12: run[1].until = "final" is invalid: allowed initial, compensated, optimised`.
"""

import copy
import itertools
import json
import math
import os
import re
import tomllib


class BatchError(Exception):
    """A bad batch file or option: the message names the file and line, or the option."""


STAGES = ("initial", "compensated", "optimised")
LAWS = ("ilc", "mirror")
JOB_SECTIONS = ("simulation", "tool", "cutting", "stock", "robot", "path", "compensation")
RESERVED = ("jobs", "logs", "status")
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
# optimiser-proc run's options, in the order they are passed.
FLAGS = {"until": "--until", "compensation": "--compensation", "record_every": "--record-every",
         "windows_ms": "--windows-ms", "feed_bounds": "--feed-bounds", "max_evaluations": "--max-evaluations",
         "cycle_time_weight": "--cycle-time-weight"}
RUN_KEYS = ("name", "job", "out", "model_file", "set", "args", *FLAGS)
VARY_KEYS = ("job", "model_file", *FLAGS)


def number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def whole(v, lo, hi):
    return isinstance(v, int) and not isinstance(v, bool) and lo <= v <= hi


def check_option(key, v):
    """None if `v` is a valid value of run key `key` (besides paths), else what is allowed."""
    if key == "until":
        return None if v in STAGES else "allowed " + ", ".join(STAGES)
    if key == "compensation":
        return None if v in LAWS else "allowed " + ", ".join(LAWS)
    if key == "record_every":
        return None if whole(v, 1, 10**12) else "allowed a whole number ≥ 1"
    if key == "max_evaluations":
        return None if whole(v, 1, 10_000) else "allowed a whole number in 1..=10000"
    if key == "cycle_time_weight":
        return None if number(v) and 0 <= v <= 100 else "allowed a number in [0, 100]"
    if key == "windows_ms":
        w = v if isinstance(v, list) else [v]
        ok = w and all(number(x) and 0 <= x <= 10_000 for x in w)
        return None if ok else "allowed a window or a list of windows, each in [0, 10000] ms"
    if key == "feed_bounds":
        ok = isinstance(v, list) and len(v) == 2 and all(number(x) for x in v)
        ok = ok and 0 < v[0] <= 1 <= v[1] <= 5 and v[0] < v[1]
        return None if ok else "allowed [lo, hi] with 0 < lo ≤ 1 ≤ hi ≤ 5 and lo < hi"
    if key == "args":
        ok = isinstance(v, list) and all(isinstance(x, str) for x in v)
        return None if ok else "allowed a list of strings (optimiser-proc run arguments)"
    if key in ("job", "model_file", "out", "name"):
        return None if isinstance(v, str) and v else "allowed a non-empty string"
    return None


def flag_value(v):
    if isinstance(v, list):
        return ",".join(flag_value(x) for x in v)
    return repr(v) if isinstance(v, float) else str(v)


def toml_value(v):
    """`v` written as a TOML value (one line)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise ValueError(f"{v!r} has no TOML form here")


def job_value_error(v):
    """None if `v` can be written into a job file, else what is allowed."""
    if isinstance(v, bool) or isinstance(v, int) or isinstance(v, str):
        return None
    if isinstance(v, float):
        return None if math.isfinite(v) else "allowed a finite number"
    if isinstance(v, list):
        return next((e for e in map(job_value_error, v) if e), None)
    return "allowed a number, a string, a boolean or a list of them"


# ---- where each key is written (tomllib gives no positions) ----

KEY = re.compile(r'^\s*((?:"(?:[^"\\]|\\.)*"|[A-Za-z0-9_-]+)(?:\s*\.\s*(?:"(?:[^"\\]|\\.)*"|[A-Za-z0-9_-]+))*)\s*=')
PART = re.compile(r'"((?:[^"\\]|\\.)*)"|([A-Za-z0-9_-]+)')


def key_parts(text):
    return [m.group(1) if m.group(1) is not None else m.group(2) for m in PART.finditer(text)]


def locate(text):
    """{key path: line} for the table headers and keys of a batch file, array elements numbered
    (("run", 0, "until"), ("sweep", 1, "vary", "cutting.feed_per_tooth_mm"))."""
    locs, counts, table = {}, {}, ()
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        m = re.match(r"^\[\[\s*([^\]]+?)\s*\]\]", line)
        if m:
            name = ".".join(key_parts(m.group(1)))
            counts[name] = counts.get(name, -1) + 1
            table = (name, counts[name])
            locs.setdefault(table, n)
            continue
        m = re.match(r"^\[\s*([^\]]+?)\s*\]", line)
        if m:
            parts = key_parts(m.group(1))
            table = (parts[0], counts[parts[0]], *parts[1:]) if parts[0] in counts else tuple(parts)
            locs.setdefault(table, n)
            continue
        m = KEY.match(raw)
        if m:
            path = table + tuple(key_parts(m.group(1)))
            locs.setdefault(path, n)
            rest = raw[m.end():]
            if "{" in rest:  # an inline table's keys, on the same line
                for k in re.finditer(r'(?:"((?:[^"\\]|\\.)*)"|([A-Za-z0-9_-]+))\s*=', rest):
                    locs.setdefault(path + (k.group(1) if k.group(1) is not None else k.group(2),), n)
    return locs


class Run:
    """One run of the batch, every path absolute."""

    def __init__(self, index, name, settings, where, line, parameters, batch_dir):
        self.index, self.name, self.line, self.parameters = index, name, line, parameters
        self.where = where  # {key: (display path, line)} of the settings, for located errors
        self.settings = settings
        self.job = os.path.normpath(os.path.join(batch_dir, settings["job"]))
        self.job_as_written = settings["job"]
        self.model_file = None
        if "model_file" in settings:
            self.model_file = os.path.normpath(os.path.join(batch_dir, settings["model_file"]))
        self.set = settings.get("set", {})
        self.out = None

    def optimiser_args(self):
        args = []
        for key, flag in FLAGS.items():
            if key in self.settings:
                args += [flag, flag_value(self.settings[key])]
        return args + list(self.settings.get("args", []))


class Batch:
    """A checked batch file: its runs expanded, numbered and named."""

    def __init__(self, path, out=None):
        self.out = os.path.abspath(out) if out else None  # the batch folder (--out), else [batch] out
        self.path = os.path.abspath(path)
        self.name = path
        self.dir = os.path.dirname(self.path)
        self.stem = os.path.splitext(os.path.basename(path))[0]
        try:
            with open(path, "rb") as fh:
                raw = fh.read()
        except OSError as e:
            raise BatchError(f"{path}: cannot read the batch file: {e.strerror}") from None
        try:
            self.text = raw.decode("utf-8")
        except UnicodeDecodeError as e:
            line = raw[: e.start].count(b"\n") + 1
            raise BatchError(f"{path}:{line}: not UTF-8 text (byte {e.start})") from None
        try:
            self.data = tomllib.loads(self.text)
        except tomllib.TOMLDecodeError as e:
            m = re.search(r"\(at line (\d+), column (\d+)\)", str(e))
            if m:
                msg = str(e)[: m.start()].strip()
                raise BatchError(f"{path}:{m.group(1)}: {msg} (column {m.group(2)})") from None
            raise BatchError(f"{path}: {e}") from None
        self.locs = locate(self.text)
        self.runs = []
        self._expand()

    def line(self, *path):
        while path:
            if path in self.locs:
                return self.locs[path]
            path = path[:-1]
        return 1

    def error(self, path, display, value, allowed):
        shown = json.dumps(value, ensure_ascii=False) if not isinstance(value, str) or value else '""'
        return BatchError(f"{self.name}:{self.line(*path)}: {display} = {shown} is invalid: {allowed}")

    def _settings(self, table, path, display, allowed_keys, skip=()):
        """The run keys of `table`, checked: {key: value}, {key: (path, display)}."""
        out, where = {}, {}
        for key, v in table.items():
            if key in skip:
                continue
            kp, kd = path + (key,), f"{display}.{key}"
            if key not in allowed_keys:
                raise BatchError(f"{self.name}:{self.line(*kp)}: {kd} is not a key here: allowed "
                                 + ", ".join(allowed_keys))
            if key == "set":
                if not isinstance(v, dict):
                    raise self.error(kp, kd, v, 'allowed a table of job keys, e.g. { "cutting.feed_per_tooth_mm" = 0.08 }')
                for jk, jv in v.items():
                    self._check_job_key(kp + (jk,), f'{kd}."{jk}"', jk, jv)
                    where["set." + jk] = (kp + (jk,), f'{kd}."{jk}"')
            else:
                bad = check_option(key, v)
                if bad:
                    raise self.error(kp, kd, v, bad)
            out[key] = v
            where.setdefault(key, (kp, kd))
        return out, where

    def _check_job_key(self, path, display, key, value):
        parts = key.split(".")
        if len(parts) != 2 or not all(parts):
            raise BatchError(f"{self.name}:{self.line(*path)}: {display}: a job key is section.key "
                             "(e.g. cutting.feed_per_tooth_mm)")
        if parts[0] == "tools":
            raise BatchError(f"{self.name}:{self.line(*path)}: {display}: [[tools]] entries cannot be set "
                             "from a batch: write a job file with them")
        if parts[0] not in JOB_SECTIONS:
            raise BatchError(f"{self.name}:{self.line(*path)}: {display}: no job section {parts[0]!r}: allowed "
                             + ", ".join(JOB_SECTIONS))
        bad = job_value_error(value)
        if bad:
            raise self.error(path, display, value, bad)

    def _expand(self):
        for key in self.data:
            if key not in ("batch", "run", "sweep"):
                raise BatchError(f"{self.name}:{self.line(key)}: [{key}] is not a table of a batch file: "
                                 "allowed [batch], [[run]], [[sweep]]")
        top = self.data.get("batch", {})
        if not isinstance(top, dict):
            raise self.error(("batch",), "batch", top, "allowed a table [batch]")
        defaults, dwhere = self._settings(top, ("batch",), "batch", RUN_KEYS[1:])
        out = defaults.pop("out", None)
        dwhere.pop("out", None)
        if self.out is None:
            self.out = (os.path.normpath(os.path.join(self.dir, out)) if out
                        else os.path.abspath(f"batch-{self.stem}"))
        order = []  # ("run" | "sweep", i) in the file's order
        for kind in ("run", "sweep"):
            items = self.data.get(kind, [])
            if not isinstance(items, list) or not all(isinstance(t, dict) for t in items):
                raise self.error((kind,), kind, items, f"allowed [[{kind}]] tables")
            order += [(kind, i) for i in range(len(items))]
        order.sort(key=lambda ki: self.line(*ki))
        for kind, i in order:
            t = self.data[kind][i]
            if kind == "run":
                self._add_run(t, (kind, i), f"run[{i}]", defaults, dwhere)
            else:
                self._add_sweep(t, (kind, i), f"sweep[{i}]", defaults, dwhere)
        if not self.runs:
            raise BatchError(f"{self.name}: no run: add [[run]] or [[sweep]] tables")
        seen_out = {}
        for r in self.runs:
            given = r.settings.get("out")
            r.out = os.path.normpath(os.path.join(self.dir, given)) if given else os.path.join(self.out, r.name)
            p, d = r.where.get("out", (r.where["name"][0], r.where["name"][1]))
            if r.out in seen_out:
                raise BatchError(f"{self.name}:{self.line(*p)}: {d}: run {r.name} writes into the folder of run "
                                 f"{seen_out[r.out]} ({r.out}): give each run its own out")
            reserved = [self.out] + [os.path.join(self.out, x) for x in RESERVED]
            if r.out in reserved:
                raise BatchError(f"{self.name}:{self.line(*p)}: {d}: {r.out} is the batch's own folder")
            seen_out[r.out] = r.name

    def _merged(self, own, where, defaults, dwhere):
        s = {k: v for k, v in defaults.items()}
        w = {k: v for k, v in dwhere.items()}
        for k, v in own.items():
            s[k] = {**defaults.get("set", {}), **v} if k == "set" else v
        w.update(where)
        return s, w

    def _add(self, name, settings, where, path, display, parameters):
        if "job" not in settings:
            raise BatchError(f"{self.name}:{self.line(*path)}: {display} has no job (job = \"FILE.toml\", "
                             "in the run or in [batch])")
        for key in ("job", "model_file"):
            if key in settings:
                p = os.path.normpath(os.path.join(self.dir, settings[key]))
                if not os.path.isfile(p):
                    kp, kd = where[key]
                    why = "is a folder" if os.path.isdir(p) else "not found"
                    raise self.error(kp, kd, settings[key], f"a file, relative to {self.dir} ({p} {why})")
                if key == "model_file" and re.search(r"\s", p):
                    kp, kd = where[key]
                    raise self.error(kp, kd, settings[key], "a path without spaces (scripts/cosim.sh splits the "
                                     "robot's command line at spaces)")
        if not NAME.fullmatch(name) or name in RESERVED:
            kp, kd = where.get("name", (path, display))
            raise self.error(kp, kd, name, "allowed a name of 1 to 64 of A-Z a-z 0-9 _ . - (first a letter or "
                             f"digit), not {', '.join(RESERVED)}")
        for r in self.runs:
            if r.name == name:
                kp, kd = where.get("name", (path, display))
                raise BatchError(f"{self.name}:{self.line(*kp)}: {kd}: a second run named {name} "
                                 f"(the first at line {r.line})")
        where = dict(where, name=where.get("name", (path, display)))
        run = Run(len(self.runs), name, settings, where, self.line(*path), parameters, self.dir)
        derive_job(self, run)  # a job key that cannot be set is refused now, at its line
        self.runs.append(run)

    def _add_run(self, t, path, display, defaults, dwhere):
        own, where = self._settings(t, path, display, RUN_KEYS)
        settings, where = self._merged(own, where, defaults, dwhere)
        params = {k: v for k, v in own.items() if k not in ("name", "job", "out", "set")}
        params.update(own.get("set", {}))
        self._add(own.get("name", f"run-{len(self.runs)}"), settings, where, path, display, params)

    def _add_sweep(self, t, path, display, defaults, dwhere):
        own, where = self._settings(t, path, display, (*RUN_KEYS, "vary"), skip=("vary",))
        if "name" not in own:
            raise BatchError(f"{self.name}:{self.line(*path)}: {display} has no name (its runs are NAME-0, NAME-1…)")
        vary = t.get("vary")
        vp, vd = path + ("vary",), f"{display}.vary"
        if not isinstance(vary, dict) or not vary:
            raise BatchError(f"{self.name}:{self.line(*vp)}: {display} has no vary table: [sweep.vary] with "
                             'key = [values…], e.g. "cutting.feed_per_tooth_mm" = [0.05, 0.1]')
        axes = []
        for key, values in vary.items():
            kp, kd = vp + (key,), f'{vd}."{key}"' if "." in key else f"{vd}.{key}"
            if not isinstance(values, list) or not values:
                raise self.error(kp, kd, values, "allowed a non-empty list of values")
            for v in values:
                if "." in key:
                    self._check_job_key(kp, kd, key, v)
                elif key not in VARY_KEYS:
                    raise BatchError(f"{self.name}:{self.line(*kp)}: {kd}: not a run key or a job key "
                                     f"(section.key): allowed {', '.join(VARY_KEYS)} or a job key")
                else:
                    bad = check_option(key, v)
                    if bad:
                        raise self.error(kp, kd, v, bad)
            axes.append((key, values, kp, kd))
        base, bwhere = self._merged(own, where, defaults, dwhere)
        combos = list(itertools.product(*[values for _, values, _, _ in axes]))
        width = len(str(len(combos) - 1))
        for k, combo in enumerate(combos):
            s = copy.deepcopy(base)
            w = dict(bwhere)
            params = {}
            for (key, _, kp, kd), v in zip(axes, combo):
                params[key] = v
                if "." in key:
                    s["set"] = {**s.get("set", {}), key: v}
                    w["set." + key] = (kp, kd)
                else:
                    s[key] = v
                    w[key] = (kp, kd)
            w["name"] = where.get("name", (path, display))
            self._add(f"{own['name']}-{k:0{width}d}", s, w, path, display, params)


def load(path, out=None):
    """The batch file at `path`, its batch folder `out` (default: its [batch] out)."""
    return Batch(path, out)


# ---- the run's copy of its job ----

HEADER = re.compile(r'^\s*\[\s*(?:"([^"]*)"|([A-Za-z0-9_-]+))\s*\]\s*(?:#.*)?$')
ANY_HEADER = re.compile(r'^\s*\[\[?\s*(?:"[^"]*"|[A-Za-z0-9_.-]+)\s*\]\]?\s*(?:#.*)?$')


def set_key(text, section, key, value):
    """`text` with `section.key = value` written on one line: the key's line replaced, else added at the end of
    its section (or a new section at the end)."""
    line = f"{key} = {toml_value(value)}"
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines[-1] += "\n"
    start = next((i for i, s in enumerate(lines) if (m := HEADER.match(s)) and section in m.groups()), None)
    if start is None:
        return "".join(lines) + f"\n[{section}]\n{line}\n"
    end = next((i for i in range(start + 1, len(lines)) if ANY_HEADER.match(lines[i])), len(lines))
    pattern = re.compile(r'^(\s*)(?:"' + re.escape(key) + '"|' + re.escape(key) + r")\s*=")
    for i in range(start + 1, end):
        m = pattern.match(lines[i])
        if m:
            lines[i] = f"{m.group(1)}{line}   # set by scripts/batch.sh\n"
            return "".join(lines)
    last = max((i for i in range(start, end) if lines[i].strip() and not lines[i].lstrip().startswith("#")))
    lines.insert(last + 1, line + "   # set by scripts/batch.sh\n")
    return "".join(lines)


def derive_job(batch, run):
    """(text of the run's job, [(source file, name beside the job)]): the job file with the run's `set` keys
    written in, and its program / STL copied beside it under their own names (the keys rewritten when the job
    named them with a folder). Checked: the text reads back as the job with exactly these changes."""
    try:
        with open(run.job, "rb") as fh:
            text = fh.read().decode("utf-8")
    except (OSError, UnicodeDecodeError) as e:
        kp, kd = run.where["job"]
        raise batch.error(kp, kd, run.job_as_written, f"a readable UTF-8 job file ({e})") from None
    try:
        expected = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise BatchError(f"{run.job}: {e} (job of run {run.name}, {batch.name}:{run.line})") from None
    changes = []
    for jk, v in run.set.items():
        section, key = jk.split(".")
        text = set_key(text, section, key, v)
        if not isinstance(expected.get(section, {}), dict):
            raise BatchError(f"{batch.name}:{batch.line(*run.where['set.' + jk][0])}: {jk}: [{section}] of "
                             f"{run.job} is not a table")
        expected.setdefault(section, {})[key] = v
        changes.append(f"{jk} = {toml_value(v)}")
    copies = []
    for section, key in (("path", "program"), ("stock", "stl")):
        ref = expected.get(section, {}).get(key)
        if not isinstance(ref, str):
            continue
        # A file named by the batch is relative to the batch file, one named by the job to the job file.
        base = batch.dir if f"{section}.{key}" in run.set else os.path.dirname(run.job)
        src = os.path.normpath(os.path.join(base, ref))
        name = os.path.basename(src)
        if not os.path.isfile(src):
            where = run.where.get(f"set.{section}.{key}", run.where["job"])
            raise BatchError(f"{batch.name}:{batch.line(*where[0])}: run {run.name}: {section}.{key} = {ref!r} "
                             f"of {run.job}: {src} not found")
        if any(n == name for _, n in copies) or name == os.path.basename(run.job):
            raise BatchError(f"{batch.name}:{run.line}: run {run.name}: {src} has the name of another file "
                             "of its job: rename one")
        copies.append((src, name))
        if ref != name:
            text = set_key(text, section, key, name)
            expected[section][key] = name
    text += f"\n# Copied by scripts/batch.sh for run {run.name} of {os.path.basename(batch.path)} from " \
            f"{run.job_as_written}" + (f"; set: {', '.join(changes)}" if changes else "") + "\n"
    try:
        same = tomllib.loads(text) == expected
    except tomllib.TOMLDecodeError:
        same = False
    if not same:
        jk = next(iter(run.set), "job")
        where = run.where.get("set." + jk, run.where["job"])
        raise BatchError(f"{batch.name}:{batch.line(*where[0])}: run {run.name}: cannot write {', '.join(changes)} "
                         f"into a copy of {run.job} (a value over several lines, or a dotted key?): write a job "
                         "file with it")
    return text, copies
