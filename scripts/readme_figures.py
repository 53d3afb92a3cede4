#!/usr/bin/env python3
"""Regenerate the figures of README.md from the commands that compute them.

Run by `make readme-figures` (which builds build/tdsim and build/libtdsim.a first and passes the
compiler flags).  It runs the real commands -- build/tdsim run / sweep / steady / bench, the
library example of the README compiled against build/libtdsim.a, and `make check` for the test
time -- reads what they print and write (summary.csv, sweep_summary.csv, cycles.csv,
steady.csv), and rewrites in place only the marked parts of README.md:

  blocks   <!-- figures:NAME begin (make readme-figures) --> ... <!-- figures:NAME end -->
  inline   <!--f:NAME-->value<!--/f-->

Every block says how and when its figures were made: model outputs are the same on any machine
that builds the same code; timings (real-time factors, the test time, memory) are measured, and
their block names the CPU, the cores and the date.

The script fails (non-zero exit, nothing written) when a command fails, a figure it expects is
missing (a file, a column, a row, a NaN), a marker of the README has no figure or a figure no
marker, or when a statement the README's text makes about the figures is no longer true (the
CLAIMS below): then the text must be revisited, not just the numbers.

Outputs go to build/readme-figures/.  `--reuse` (for working on this script) skips a command
whose outputs are already there; its timings are then as old as those outputs.
`--only=calibration` runs only the calibration walk and rewrites only its figures;
`--only=diagnosis` the same for the diagnosis walk and the hidden-effect sets.
Standard library only (python3 from Debian).
"""

import csv
import datetime
import math
import os
import re
import shlex
import shutil
import subprocess
import sys
import textwrap
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join("build", "readme-figures")
TDSIM = os.path.join("build", "tdsim")
README = "README.md"
FILES = (README, "data/maps/README.md")  # the files whose marked figures are rewritten
NOMINAL = "cases/load_step_10_75.ini"
FULL_LOAD = "cases/full_load_curve.ini"
AFR_STOICH = 14.98  # C12H26 + 18.5 (O2 + 3.76 N2), as in tests/test_studies.c

REUSE = "--reuse" in sys.argv[1:]
# --only=calibration: run only the calibration walk and rewrite only its blocks (the others and
# their timings stay as they are)
ONLY = [a.split("=", 1)[1] for a in sys.argv[1:] if a.startswith("--only=")]


class Missing(Exception):
    """A command failed or a figure is not where it should be."""


def die(msg):
    sys.stderr.write("readme_figures: %s\n" % msg)
    sys.exit(1)


# ------------------------------------------------------------------------------ running


def child_env():
    """The environment of the commands: a nested make must not inherit this make's jobserver."""
    env = dict(os.environ)
    for k in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL", "MAKEOVERRIDES"):
        env.pop(k, None)
    env["LC_ALL"] = "C"
    return env


def run(cmd, name, expect=(), reuse=True):
    """Run cmd (a list) from the project root; its stdout/stderr are kept in OUT/name.stdout and
    .stderr.  Returns (stdout, stderr, wall seconds, peak resident kB sampled every 20 ms).
    With --reuse and every file of expect present, the kept outputs are returned instead of
    running again."""
    so = os.path.join(OUT, name + ".stdout")
    se = os.path.join(OUT, name + ".stderr")
    st = os.path.join(OUT, name + ".time")
    if REUSE and reuse and all(os.path.exists(p) for p in (so, se, st) + tuple(expect)):
        with open(so) as f, open(se) as g, open(st) as h:
            wall, rss = h.read().split()
            return f.read(), g.read(), float(wall), int(rss)
    sys.stderr.write("readme_figures: %s\n" % " ".join(shlex.quote(c) for c in cmd))
    with open(so, "w") as fo, open(se, "w") as fe:
        t0 = time.monotonic()
        p = subprocess.Popen(cmd, stdout=fo, stderr=fe, env=child_env())
        rss = 0
        while p.poll() is None:  # (rusage would count the forked python image as well)
            rss = max(rss, peak_rss_kb(p.pid))
            time.sleep(0.02)
        wall = time.monotonic() - t0
    with open(so) as f, open(se) as g:
        out, err = f.read(), g.read()
    if p.returncode != 0:
        raise Missing("%s failed (exit %d):\n%s%s" % (" ".join(cmd), p.returncode, out, err))
    for path in expect:
        if not os.path.exists(path):
            raise Missing("%s did not write %s" % (" ".join(cmd), path))
    with open(st, "w") as h:
        h.write("%.3f %d\n" % (wall, rss))
    return out, err, wall, rss


def peak_rss_kb(pid):
    """The high-water mark of a running process's resident memory (VmHWM), kB; 0 if gone."""
    try:
        with open("/proc/%d/status" % pid) as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except (OSError, ValueError):
        pass
    return 0


def kept(name, compute):
    """A value of the run kept in OUT/name.value: computed now, or with --reuse the kept one (so
    that reused timings keep their own date and load)."""
    path = os.path.join(OUT, name + ".value")
    if REUSE and os.path.exists(path):
        with open(path) as fh:
            return fh.read().strip()
    v = compute()
    with open(path, "w") as fh:
        fh.write(v + "\n")
    return v


def tdsim(args, name, expect=()):
    return run([TDSIM] + args, name, expect)


# ------------------------------------------------------------------------------ reading


def read_csv(path):
    if not os.path.exists(path):
        raise Missing("%s: no such file" % path)
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise Missing("%s: no rows" % path)
    return rows


def num(row, col, where, allow_nan=False):
    if col not in row:
        raise Missing("%s: no column %s" % (where, col))
    try:
        v = float(row[col])
    except ValueError:
        raise Missing("%s: %s = %r is not a number" % (where, col, row[col]))
    if math.isnan(v) and not allow_nan:
        raise Missing("%s: %s is nan" % (where, col))
    return v


class Run:
    """A run directory: summary.csv (one row) and cycles.csv."""

    def __init__(self, d):
        self.dir = d
        self.summary = read_csv(os.path.join(d, "summary.csv"))[0]
        self.rows = read_csv(os.path.join(d, "cycles.csv"))

    def s(self, col, allow_nan=False):
        return num(self.summary, col, self.dir + "/summary.csv", allow_nan)

    def text(self, col):
        if col not in self.summary:
            raise Missing("%s/summary.csv: no column %s" % (self.dir, col))
        return self.summary[col]

    def series(self, col):
        return [num(r, col, "%s/cycles.csv cycle %s" % (self.dir, r.get("cycle")))
                for r in self.rows]

    def at(self, col, cycle):
        """cycles.csv column at a 1-based cycle."""
        for r in self.rows:
            if r["cycle"] == str(cycle):
                return num(r, col, "%s/cycles.csv cycle %d" % (self.dir, cycle))
        raise Missing("%s/cycles.csv: no cycle %d" % (self.dir, cycle))


class Sweep:
    """A sweep directory: sweep_summary.csv and a run directory per variant."""

    def __init__(self, d):
        self.dir = d
        self.rows = read_csv(os.path.join(d, "sweep_summary.csv"))
        self.labels = [r["label"] for r in self.rows]

    def row(self, label):
        for r in self.rows:
            if r["label"] == label:
                return r
        raise Missing("%s/sweep_summary.csv: no variant %s" % (self.dir, label))

    def s(self, label, col, allow_nan=False):
        return num(self.row(label), col, "%s/sweep_summary.csv %s" % (self.dir, label), allow_nan)

    def run(self, label):
        self.row(label)
        return Run(os.path.join(self.dir, label))


# ------------------------------------------------------------------------------ formatting


def f(x, d=2):
    return "%.*f" % (d, x)


def thousands(x):
    return "{:,.0f}".format(x)


def sig(x, n=2):
    """x with n significant digits ("0.0047", "2.5", "9e-06")."""
    if abs(x) >= 10 ** n:
        return "%.0f" % x
    s = "%.*g" % (n, x)
    m = re.fullmatch(r"(-?[\d.]+)e([+-])0*(\d+)", s)
    return "%se%s%s" % (m.group(1), "-" if m.group(2) == "-" else "", m.group(3)) if m else s


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    for r in rows:
        lines.append("| " + " | ".join(r) + " |")
    return "\n".join(lines)


def md_escape(s):
    return s.replace("|", "\\|")


# ------------------------------------------------------------------------------ the machine


def machine():
    cpu = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    cores = os.cpu_count() or 0
    return cpu, cores


def load_average():
    try:
        return os.getloadavg()[0]
    except OSError:
        return float("nan")


def commit():
    try:
        h = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                           text=True, check=True).stdout.strip()
        # the code and data that compute the figures (not the READMEs the script rewrites)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--",
                                "src", "include", "cases", "data", ":!*.md", "Makefile"],
                               capture_output=True, text=True, check=True).stdout.strip()
        return h + (" with uncommitted changes" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "a tree outside git"


# ------------------------------------------------------------------------------ the runs


def run_all():
    if not REUSE and os.path.isdir(OUT):
        shutil.rmtree(OUT)  # no figure read from an earlier run's file
    os.makedirs(OUT, exist_ok=True)
    R = {}

    def rundir(name, args):
        d = os.path.join(OUT, name)
        tdsim(["run"] + args + ["--out", d, "--no-plots", "--quiet"], name,
              [os.path.join(d, "summary.csv")])
        return Run(d)

    def sweepdir(name, case):
        d = os.path.join(OUT, name)
        tdsim(["sweep", case, "--out", d, "--no-plots", "--quiet"], name,
              [os.path.join(d, "sweep_summary.csv")])
        sw = Sweep(d)
        for r in sw.rows:
            if r["status"] == "failed":
                raise Missing("%s: variant %s failed: %s" % (case, r["label"], r["message"]))
        return sw

    # the nominal step and the 900 % rigid step on their own
    R["nominal"] = rundir("nominal", [NOMINAL])
    R["rigid900"] = rundir("rigid900", ["cases/load_step_900_rigid.ini"])

    # every study, and the full-load curve
    R["studies"] = {}
    for fn in sorted(os.listdir("cases")):
        m = re.fullmatch(r"study_(\w+)\.ini", fn)
        if m:
            R["studies"][m.group(1)] = sweepdir("study_" + m.group(1), "cases/" + fn)
    if not R["studies"]:
        raise Missing("no cases/study_*.ini")
    R["full_load"] = sweepdir("full_load_curve", FULL_LOAD)

    # steady-state searches: accelerated against plain
    def steady(name, case, sets, plain):
        d = os.path.join(OUT, name)
        args = ["steady", case, "--out", d] + [a for s in sets for a in ("--set", s)]
        if plain:
            args.append("--plain")
        out, err, _, _ = tdsim(args, name, [os.path.join(d, "steady.csv")])
        m = re.search(r"^steady state: (\d+) cycle evaluations", out, re.M)
        if not m:
            raise Missing("%s: no 'steady state: N cycle evaluations' in its output" % name)
        phases = re.findall(r"steady state \(([^)]*)\): (\d+) cycle evaluations", err)
        if not phases:
            raise Missing("%s: no per-phase evaluations on stderr" % name)
        if sum(int(n) for _, n in phases) != int(m.group(1)):
            raise Missing("%s: the stages' evaluations do not add up to the total" % name)
        row = read_csv(os.path.join(d, "steady.csv"))[0]
        return {"evals": int(m.group(1)), "phases": [(p, int(n)) for p, n in phases],
                "row": row, "where": d + "/steady.csv"}

    point = ["sweep.key=", "sweep.values=", "operating.speed_rpm=1317", "steady.tol=1e-6",
             "solver.scheme=fixed"]
    R["steady"] = {
        "nominal_acc": steady("steady_nominal", NOMINAL, [], False),
        "nominal_plain": steady("steady_nominal_plain", NOMINAL, [], True),
        # the fixed point itself, to measure where the default search stops
        "nominal_tight": steady("steady_nominal_tight", NOMINAL, REF_STEADY, False),
        "full_acc": steady("steady_full_1317", FULL_LOAD, point, False),
        "full_plain": steady("steady_full_1317_plain", FULL_LOAD, point + ["steady.max_cycles=600"],
                             True),
    }

    # numerics: the nominal step with other schemes against a 1/16 deg RK4 reference
    fixed = ["--set", "solver.scheme=fixed"]
    R["conv"] = {
        # the reference's steady state converged as tdsim bench --reference converges it, so
        # that the deviations are the schemes' own and not the search's stopping point
        "ref": rundir("conv_ref_rk4_16th_tight", [NOMINAL] + fixed + [
            "--set", "solver.step_closed_deg=0.0625", "--set", "solver.step_open_deg=0.0625"]
            + [a for s in REF_STEADY for a in ("--set", s)]),
        "fixed_4th": rundir("conv_fixed_4th", [NOMINAL] + fixed),
        "fixed_8th": rundir("conv_fixed_8th", [NOMINAL] + fixed + [
            "--set", "solver.step_closed_deg=0.125", "--set", "solver.step_open_deg=0.25"]),
        "adaptive": R["nominal"],
        "adaptive_1e-5": rundir("conv_adaptive_1e-5", [NOMINAL, "--set", "solver.rtol=1e-5"]),
        "bs3": rundir("conv_bs3", [NOMINAL, "--set", "solver.method=bs3", "--set",
                                   "solver.rtol=1e-4", "--set", "solver.atol_scale=1e-6"]),
        "orifice_095": rundir("conv_orifice_0.95",
                              [NOMINAL, "--set", "solver.orifice_pi_lin=0.95"]),
    }

    # the regression guard's premise: at its rtol 1e-6 against the same run at 1e-8, how far each
    # column moves (relative to its largest value, as tests/test_golden.c compares)
    R["golden"] = {"at": rundir("golden_rtol_1e-6", [NOMINAL, "--set", "solver.rtol=1e-6"]),
                   "tight": rundir("golden_rtol_1e-8", [NOMINAL, "--set", "solver.rtol=1e-8"])}

    # the single cylinder on its adaptive default, the paper's fixed steps and a 1/16 deg reference
    sc = "cases/single_cylinder_fired.ini"
    fixed = ["--set", "solver.scheme=fixed"]
    ref = fixed + ["--set", "solver.step_closed_deg=0.0625", "--set", "solver.step_open_deg=0.0625"]
    R["single"] = {
        "fired": rundir("single_fired", [sc]),
        "fired_fixed": rundir("single_fired_fixed", [sc] + fixed),
        "fired_ref": rundir("single_fired_ref", [sc] + ref),
        "motored": rundir("single_motored", ["cases/single_cylinder_motored.ini"]),
    }

    # the shipped single-cylinder DI research engine (README, "Your own engine")
    R["tv1"] = {"fired": rundir("tv1_fired", ["cases/kirloskar_tv1_fired.ini"]),
                "motored": rundir("tv1_motored", ["cases/kirloskar_tv1_motored.ini"])}

    # the library example of the README, compiled against build/libtdsim.a and run
    R["library"] = library_example()

    # the calibration walk (cases/calibrate_*.ini and the README's chained case)
    R["calibration"] = calibration_runs()

    # the diagnosis walk and the hidden-effect sets (data/testbed/hidden/)
    R["diagnosis"] = diagnosis_runs()

    # timings last, on an otherwise idle script: make bench three times (best and range), the
    # memory at 100 and 1000 cycles, the single cylinder, the test suite
    R["load_before_timing"] = kept("load_before_timing", lambda: "%.2f" % load_average())
    R["bench"] = []
    for i in range(2):
        out, _, _, _ = run(["make", "--no-print-directory", "bench"], "bench_%d" % (i + 1))
        R["bench"].append(parse_make_bench(out, "make bench (%d)" % (i + 1)))
    R["rss"] = R["bench"][0]["rss"]
    out, _, _, _ = tdsim(["bench", "cases/load_step_10_75.ini", "--steps"], "bench_steps")
    R["steps"] = parse_steps(out)
    R["knobs"] = []
    for key, val in KNOBS:
        name = "bench_knob_%s_%s" % (key.split(".")[1], val)
        out, _, _, _ = tdsim(["bench", "cases/load_step_10_75.ini", "--reference", "--set",
                              "%s=%s" % (key, val)], name)
        R["knobs"].append((key, val, parse_bench(out, "this", name), parse_deviation(out, name)))
    R["single_bench"] = {}
    for case in ("motored", "fired"):
        for scheme in ("fixed", "adaptive"):
            out, _, _, _ = tdsim(["bench", "cases/single_cylinder_%s.ini" % case, "--set",
                                  "solver.scheme=" + scheme],
                                 "bench_single_%s_%s" % (case, scheme))
            R["single_bench"][(case, scheme)] = parse_bench(out, "this",
                                                            "bench single %s %s"
                                                            % (case, scheme))
    R["tests"] = test_suite()
    R["load_after_timing"] = kept("load_after_timing", lambda: "%.2f" % load_average())
    R["date"] = kept("date", lambda: datetime.date.today().isoformat())
    R["commit"] = kept("commit", commit)
    return R


def parse_steps(text):
    """The step anatomy `tdsim bench --steps` prints: its lines from the total on, the windows
    (from, to, steps, rejected, RHS, mean step, RHS share) and the limiting states."""
    i = text.find("steps of the transient")
    if i < 0:
        raise Missing("tdsim bench --steps: no step anatomy in its output")
    lines = text[i:].rstrip("\n").split("\n")
    m = re.search(r": (\d+) accepted \(the solver counted (\d+)\)", lines[0])
    if not m:
        raise Missing("tdsim bench --steps: no total line")
    win = []
    for ln in lines:
        w = re.match(r"\s+(\d+)-(\d+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+) deg\s+([\d.]+)$",
                     ln)
        if w:
            win.append([float(x) for x in w.groups()])
    if len(win) != 12:
        raise Missing("tdsim bench --steps: %d windows, not 12" % len(win))
    kinds = []
    for ln in lines:
        k = re.match(r"\s+(\S+)\s+([\d.]+)\s+([\d.]+)\s+(\d+)-(\d+) \(([\d.]+) %\)", ln)
        if k:
            kinds.append((k.group(1), float(k.group(2)), int(k.group(4)), int(k.group(5)),
                          float(k.group(6))))
    h = re.search(r"held by a cylinder's state at 300-390 deg .*?: ([\d.]+) % of the steps; "
                  r"at 660-60 deg .*?: ([\d.]+) %; elsewhere ([\d.]+) %; by an engine-level "
                  r"state ([\d.]+) %", text)
    if not h or not kinds:
        raise Missing("tdsim bench --steps: no holding cylinders' angles")
    return {"lines": lines, "accepted": int(m.group(1)), "counted": int(m.group(2)),
            "windows": win, "kinds": kinds, "held": [float(x) for x in h.groups()]}


def parse_bench(text, who, what):
    """The two lines `tdsim bench` prints for one run (who: "this" or "baseline")."""
    p1 = (r"^%s: real-time factor ([\d.]+) x end to end \(([\d.]+) s wall for ([\d.]+) s, "
          r"steady state (\d+) cycle evaluations\), ([\d.]+) x transient only" % who)
    p2 = (r"^%s: ([\d.]+) ms per engine cycle, (\d+) steps and (\d+) RHS evaluations per "
          r"cycle, RHS ([\d.]+) us per evaluation \((\d+) cylinders?\), (\d+) %% of the wall "
          r"time" % who)
    m1, m2 = re.search(p1, text, re.M), re.search(p2, text, re.M)
    if not m1 or not m2:
        raise Missing("%s: no '%s:' lines of tdsim bench in its output" % (what, who))
    return {"rtf_total": float(m1.group(1)), "wall": float(m1.group(2)),
            "steady": int(m1.group(4)), "rtf": float(m1.group(5)), "ms": float(m2.group(1)),
            "steps": int(m2.group(2)), "rhs": int(m2.group(3)), "rhs_us": float(m2.group(4)),
            "ncyl": int(m2.group(5)), "share": float(m2.group(6))}


# the steady-state search of a reference run, as tdsim bench --reference converges it
# (BENCH_REF_STEADY_TOL, BENCH_REF_SHAFT_TOL of include/tdsim/bench.h; parse_make_bench checks the
# tolerance bench prints against the first)
REF_STEADY = ["steady.tol=1e-6", "steady.shaft_power_tol=1e-5"]


def parse_deviation(text, what):
    """The line `tdsim bench --reference` prints: the largest deviation from the reference."""
    m = re.search(r"^deviation from the 1/16 deg RK4 reference \((?P<wall>[\d.]+) s"
                  r"(?:; its steady state to tol (?P<rtol>\S+): (?P<revals>\d+) cycle evaluations, "
                  r"residual (?P<rres>\S+))?\): largest (?P<pct>[\d.]+) % "
                  r"\((?P<col>\S+), cycle (?P<cycle>\d+)\); events (?P<deg>[\d.]+) deg "
                  r"\((?P<deg_col>\S+)\), (?P<ms>[\d.]+) ms \((?P<ms_col>\S+)\)",
                  text, re.M)
    if not m:
        raise Missing("%s: no deviation line of tdsim bench --reference" % what)
    g = m.groupdict()
    return {"pct": float(g["pct"]), "col": g["col"], "cycle": int(g["cycle"]),
            "deg": float(g["deg"]), "deg_col": g["deg_col"], "ms": float(g["ms"]),
            "ms_col": g["ms_col"], "ref_evals": int(g["revals"]) if g["revals"] else 0,
            "ref_residual": float(g["rres"]) if g["rres"] else None,
            "ref_tol": float(g["rtol"]) if g["rtol"] else None}


KNOBS = [("solver.rtol", "1e-4"), ("solver.rtol", "2e-4"), ("solver.rtol", "5e-4"),
         ("solver.atol_scale", "1e-4")]


def parse_make_bench(text, what):
    """What scripts/bench.sh prints (make bench): see its header for the five parts."""
    def grab(pat, n=1):
        m = re.search(pat, text, re.M)
        if not m:
            raise Missing("%s: no line matching '%s'" % (what, pat))
        return m.groups() if n > 1 else m.group(1)
    nominal = text.split("== 2.")[0]
    single = text.split("== 2.")[1].split("== 4.")[0]
    r = {"baseline": parse_bench(nominal, "baseline", what),
         "this": parse_bench(nominal, "this", what)}
    up = grab(r"^speed-up against the baseline: ([\d.]+) x end to end, ([\d.]+) x transient "
              r"\(median of (\d+) pairs in turn; end to end ([\d.]+)-([\d.]+)\)", 5)
    r["speedup_total"], r["speedup_transient"] = float(up[0]), float(up[1])
    r["speedup_pairs"], r["speedup_lo"], r["speedup_hi"] = int(up[2]), float(up[3]), float(up[4])
    r["dev"] = parse_deviation(nominal, what)
    dv = r["dev"]
    if not dv["ref_evals"]:
        raise Missing("%s: the nominal step's reference printed no steady-state search" % what)
    if dv["ref_tol"] != float(REF_STEADY[0].split("=")[1]):
        raise Missing("%s: the reference's steady.tol %g is not the script's %s" % (
            what, dv["ref_tol"], REF_STEADY[0]))
    if not dv["ref_residual"] <= dv["ref_tol"]:
        raise Missing("%s: the reference's steady residual %g is above its tolerance" % (
            what, dv["ref_residual"]))
    sd = grab(r"^steady state: (\d+) cycle evaluations cold, (\d+) warm \(from (\S+)\), (\d+) "
              r"by plain relaxation", 4)
    r["steady"] = {"cold": int(sd[0]), "warm": int(sd[1]), "from": sd[2], "plain": int(sd[3])}
    r["single"] = parse_bench(single, "this", what + " (single cylinder)")
    r["single_cps"] = float(re.search(r"^(\d+) cycles per second", single, re.M).group(1))
    sw = grab(r"^1 thread ([\d.]+) s, 2 threads ([\d.]+) s: ([\d.]+) x \(two 1-thread runs at "
              r"once [\d.]+ s: the machine gives two processes ([\d.]+) x\)", 4)
    r["sweep"] = [float(x) for x in sw]
    r["rss"] = {int(n): int(k) for n, k in
                re.findall(r"^\s*(\d+) cycles: peak memory: (\d+) kB resident", text, re.M)}
    if sorted(r["rss"]) != [100, 1000]:
        raise Missing("%s: no peak memory at 100 and 1000 cycles" % what)
    return r


def test_suite():
    """Build everything make check needs, then time make check itself."""
    tests = sorted("build/tests/" + fn[:-2] for fn in os.listdir("tests")
                   if fn.startswith("test_") and fn.endswith(".c"))
    ncpu = str(os.cpu_count() or 1)
    run(["make", "--no-print-directory", "-j" + ncpu, "build/tdsim", "build/tdfuzz"] + tests,
        "tests_build", reuse=False)
    # the portable build make check compares with (scripts/same_results.sh)
    run(["make", "--no-print-directory", "-j" + ncpu, "BUILD=build/portable", "ARCH=", "LTO=",
         "build/portable/tdsim"], "tests_build_portable", reuse=False)
    out, _, wall, _ = run(["make", "--no-print-directory", "check"], "make_check")
    m = re.search(r"^tests: (\d+) binaries, (\d+) failed", out, re.M)
    if not m or m.group(2) != "0":
        raise Missing("make check: no 'tests: N binaries, 0 failed' line")
    if not re.search(r"^PASS same results: ", out, re.M):
        raise Missing("make check: no 'PASS same results' line")
    per = [(n, int(t)) for n, t in re.findall(r"^PASS (\S+) \((\d+) s\)", out, re.M)]
    if len(per) != int(m.group(1)):
        raise Missing("make check: %d PASS lines for %s binaries" % (len(per), m.group(1)))
    return {"binaries": int(m.group(1)), "wall": wall, "per": per}


def library_example():
    """Compile the README's library example against build/libtdsim.a and run it."""
    with open(README) as fh:
        text = fh.read()
    m = re.search(r"<!-- example:library begin -->\s*```c\n(.*?)```\s*<!-- example:library end -->",
                  text, re.S)
    if not m:
        raise Missing("README.md: no C block between <!-- example:library begin/end -->")
    src = os.path.join(OUT, "library_example.c")
    exe = os.path.join(OUT, "library_example")
    with open(src, "w") as fh:
        fh.write(m.group(1))
    cc = os.environ.get("TDSIM_CC", "cc")
    cflags = shlex.split(os.environ.get("TDSIM_CFLAGS", "-std=c11 -O2 -Iinclude"))
    ldlibs = shlex.split(os.environ.get(
        "TDSIM_LDLIBS", "-lsundials_arkode -lsundials_kinsol -lsundials_nvecserial -lnlopt "
        "-linih -lpthread -lm"))
    run([cc] + cflags + ["-o", exe, src, "build/libtdsim.a"] + ldlibs, "library_example_cc",
        reuse=False)
    out, _, _, _ = run([exe], "library_example", reuse=False)
    return {"cmd": " ".join([cc] + cflags + ["-o", "example", "example.c", "build/libtdsim.a"]
                            + ldlibs), "out": out}


# ------------------------------------------------------------------------------ parameters


def tol_text(v):
    """A tolerance as a README writes it: 0.0002 -> 2e-4."""
    m, e = ("%.0e" % float(v)).split("e")
    return "%se%d" % (m, int(e))


def registry():
    """`tdsim params`: {section: {key: default text}}."""
    out, _, _, _ = tdsim(["params"], "params")
    reg, sec = {}, None
    for line in out.splitlines():
        m = re.match(r"\[(\w+)\]", line)
        if m:
            sec = reg.setdefault(m.group(1), {})
        elif sec is not None and line.startswith("  "):
            cells = re.split(r"\s{2,}", line.strip())
            if len(cells) >= 3:
                sec[cells[0]] = cells[2]
    if not reg:
        raise Missing("tdsim params printed no sections")
    return reg


FILE_SUFFIXES = {"csv", "png", "gp", "log", "ini", "md", "c", "h", "a", "py", "sh"}


def check_keys(reg, texts, C):
    """Every `section.key` the texts show in code spans must be a registered key."""
    bad = set()
    for path, text in texts.items():
        for span in re.findall(r"`([^`\n]+)`", text):
            for sec, key in re.findall(r"(?<![\w/.-])([a-z_]+)\.([A-Za-z][A-Za-z0-9_]*)", span):
                if key in FILE_SUFFIXES or sec not in reg:
                    continue
                base = re.sub(r"_cyl\d+$", "", key)
                if key not in reg[sec] and base not in reg[sec]:
                    bad.add("%s: %s.%s" % (path, sec, key))
    C.append(("every section.key named in the READMEs is a parameter (not: %s)"
              % (", ".join(sorted(bad)) or "none"), not bad))


def check_defaults(reg, C):
    """The parameter values the README's text states (and derives) are the registry's."""
    def default(sec, key):
        try:
            return float(reg[sec][key])
        except (KeyError, ValueError):
            raise Missing("tdsim params: no numeric default for %s.%s" % (sec, key))

    stated = {("steady", "tol"): 2e-4, ("steady", "anderson_depth"): 5,
              ("steady", "warmup_cycles"): 3, ("steady", "shaft_power_tol"): 1e-3,
              ("run", "recovery_band_pct"): 0.5, ("run", "stall_speed_rpm"): 500,
              ("run", "trace_step_deg"): 0.25, ("combustion", "act_K"): 7800,
              ("combustion", "jet_mixing"): 4, ("combustion", "smd_ref_um"): 40,
              ("solver", "rtol"): 5e-5, ("solver", "atol_scale"): 1e-5, ("solver", "orifice_pi_lin"): 0.98,
              ("solver", "step_closed_deg"): 0.25, ("solver", "step_open_deg"): 0.5,
              ("governor", "rack_max_mm"): 12, ("governor", "a3_s2_per_rad4"): 0}
    # the governor's derivation (README, "Governor"): 4 Hz, zeta 0.6, 6 % band at 1180 rpm
    w = 1180 * 2 * math.pi / 60
    a2 = -(2 * math.pi * 4 / w) ** 2
    stated[("governor", "a2_per_rad2")] = a2
    stated[("governor", "a1_per_rad")] = -2 * 0.6 * math.sqrt(-a2)
    stated[("governor", "a4_mm_s2_per_rad4")] = a2 * 12 / (w * w * (1.06 ** 2 - 1))
    for (sec, key), v in stated.items():
        d = default(sec, key)
        C.append(("%s.%s defaults to %s as the README says (tdsim params: %s)"
                  % (sec, key, sig(v, 3), reg[sec][key]),
                  abs(d - v) <= 5e-3 * abs(v) if v else d == 0))
    # combustion.k1 and k2 default to auto: the chamber type's constants of comb.h
    with open("include/tdsim/comb.h") as fh:
        comb_h = fh.read()
    for name, v in (("COMB_K1_IDI", 0.008), ("COMB_K2_IDI", 1e6), ("COMB_K1_DI", 0.010),
                    ("COMB_K2_DI", 4e6)):
        m = re.search(r"#define %s ([0-9.eE+-]+)" % name, comb_h)
        C.append(("%s is %s as the README says (comb.h: %s)" % (name, sig(v, 3),
                                                                 m.group(1) if m else "none"),
                  bool(m) and abs(float(m.group(1)) - v) <= 1e-12 * v))


# ------------------------------------------------------------------------------ record.c


def columns_of_record_c():
    """The column tables of src/run/record.c: cycles (engine-level, per cylinder) and summary,
    each as (name, unit, meaning) in the order they are written."""
    with open("src/run/record.c") as fh:
        text = fh.read()

    def body(name):
        m = re.search(r"static const record_col %s\[\] = \{(.*?)\n\};" % name, text, re.S)
        if not m:
            raise Missing("src/run/record.c: no table %s" % name)
        return m.group(1)

    strs = r'((?:"(?:[^"\\]|\\.)*"\s*)+)'

    def joined(s):
        return "".join(re.findall(r'"((?:[^"\\]|\\.)*)"', s))

    entry = re.compile(r"\b([EKN])\(\s*(\w+)\s*,\s*\"([^\"]*)\"\s*,\s*\d+\s*,\s*" + strs
                       + r"\)", re.S)
    eng, cyl = [], []
    for kind, name, unit, meaning in entry.findall(body("cycle_cols")):
        (eng if kind == "E" else cyl).append((name, unit, joined(meaning)))
    summ = []
    sb = body("summary_cols")
    lit = re.compile(r"\{\s*\"(\w+)\"\s*,\s*\"([^\"]*)\"\s*,\s*" + strs + r",\s*0\s*,", re.S)
    items = [(m.start(), (m.group(1), m.group(2), joined(m.group(3)))) for m in lit.finditer(sb)]
    items += [(m.start(), (m.group(2), m.group(3), joined(m.group(4)))) for m in entry.finditer(sb)]
    summ = [c for _, c in sorted(items)]
    if not eng or not cyl or not summ:
        raise Missing("src/run/record.c: a column table is empty")
    return eng, cyl, summ


def check_columns(eng, cyl, summ, R):
    """The tables read from record.c must be what the commands write."""
    run_ = R["nominal"]
    expect = ["cycle"] + [c[0] for c in eng] + ["%s_cyl%d" % (c[0], k) for k in range(1, 7)
                                                 for c in cyl]
    got = list(run_.rows[0].keys())
    if got != expect:
        raise Missing("the cycles.csv columns read from src/run/record.c differ from the header "
                      "of %s/cycles.csv" % run_.dir)
    if list(run_.summary.keys()) != [c[0] for c in summ]:
        raise Missing("the summary.csv columns read from src/run/record.c differ from "
                      "%s/summary.csv" % run_.dir)


# ------------------------------------------------------------------------------ figures


def pct_dev(run_, ref, col):
    """Largest deviation of a cycles.csv column from the reference over the run, relative to the
    reference's largest magnitude, in %."""
    a, r = run_.series(col), ref.series(col)
    if len(a) != len(r):
        raise Missing("%s and %s have different cycle counts" % (run_.dir, ref.dir))
    scale = max(abs(x) for x in r)
    return 100 * max(abs(x - y) for x, y in zip(a, r)) / scale


STUDY_ORDER = ("load_type", "load_time", "turbo_inertia", "faulty_pump", "wall_temperature",
               "exhaust_volume", "exhaust_layout", "aftercooler")  # the paper's Figs. 4-11


def study_rank(name):
    return (STUDY_ORDER.index(name), "") if name in STUDY_ORDER else (len(STUDY_ORDER), name)


def fall_after_minimum(speeds):
    """Largest fall of the cycle-mean speed after its minimum (a pulsating recovery falls back)."""
    i0 = speeds.index(min(speeds))
    worst, peak = 0.0, speeds[i0]
    for s in speeds[i0:]:
        peak = max(peak, s)
        worst = max(worst, peak - s)
    return worst


def figures(R, eng, cyl, summ):
    """Returns (blocks, inline, claims): block name -> markdown, inline name -> text, and
    (statement, true?) pairs that the README's own text relies on."""
    B, F, C = {}, {}, []
    now = R["date"]
    cpu, cores = machine()
    rev = R["commit"]
    computed = "*Computed by `make readme-figures` (tdsim %s, %s); model outputs, not " \
               "timings.*" % (rev, now)

    def measured(extra=""):
        return ("*Measured by `make readme-figures` on %s, %d cores, %s (tdsim %s; load average "
                "%.1f before the timings, %.1f after)%s.*"
                % (cpu, cores, now, rev, float(R["load_before_timing"]),
                   float(R["load_after_timing"]), extra))

    nom = R["nominal"]
    S = R["studies"]

    # -------------------------------------------------------------- provenance
    B["provenance"] = (
        "*Every figure in this README is computed by `make readme-figures` from what the "
        "commands print and write ([Regenerating the figures](#regenerating-the-figures)); the "
        "last run: %s, tdsim %s; timings measured on %s, %d cores.*" % (now, rev, cpu, cores))

    # -------------------------------------------------------------- the nominal step
    s = nom.s
    rec = "%s s" % f(s("recovery_time_s")) if s("recovered") == 1 else "not recovered"
    stop = s("rack_stop_cycle")
    B["nominal"] = "\n".join([
        computed, "",
        table(["quantity", "value"], [
            ["status", nom.text("status")],
            ["speed: initial / minimum (cycle) / final",
             "%s / %s (%d) / %s rpm" % (f(s("speed_initial_rpm"), 1), f(s("speed_min_rpm"), 1),
                                        s("speed_min_cycle"), f(s("speed_final_rpm"), 1))],
            ["droop: max / final", "%s / %s %%" % (f(s("droop_max_pct")), f(s("droop_final_pct")))],
            ["recovery (`recovered`, `recovery_time_s`)",
             "%s" % (("recovered, " + rec) if s("recovered") == 1 else "not recovered")],
            ["rack: max", "%s mm, %s" % (f(s("rack_max_mm")), "its full-load stop never reached"
                                         if stop < 0 else "at its stop in cycle %d" % stop)],
            ["final boost / turbocharger speed",
             "%s bar / %s rpm" % (f(s("boost_final_bar"), 3), thousands(s("tc_final_rpm")))],
            ["steady-state search", "%d cycle evaluations" % s("steady_cycle_evals")],
        ])])
    F["nominal_cycles"] = "%d" % s("cycles")

    # -------------------------------------------------------------- the 900 % rigid step
    r9 = R["rigid900"]
    if r9.text("status") != "stalled":
        raise Missing("cases/load_step_900_rigid.ini did not stall")
    F["rigid900_stall_cycle"] = "%d" % r9.s("stall_cycle")
    F["rigid900_rows"] = "%d" % len(r9.rows)

    # -------------------------------------------------------------- studies: key numbers
    rows = []
    for study, sw in sorted(S.items(), key=lambda kv: study_rank(kv[0])):
        for i, label in enumerate(sw.labels):
            g = lambda c, nan=False: sw.s(label, c, nan)
            status = sw.row(label)["status"]
            if g("recovered") == 1:
                recov = "yes, %s s" % f(g("recovery_time_s"))
            else:
                recov = "no"
            rs = g("rack_stop_cycle")
            rows.append([
                ("`study_%s`" % study) if i == 0 else "",
                "`%s`" % label,
                f(g("droop_max_pct")),
                "%s (%d)" % (f(g("speed_min_rpm"), 1), g("speed_min_cycle")),
                f(g("droop_final_pct")),
                recov,
                "—" if rs < 0 else "%d" % rs,
                "**stalled** in cycle %d" % g("stall_cycle") if status == "stalled" else status,
            ])
    B["studies"] = "\n".join([
        computed + " Each row is a variant of `cases/study_*.ini` (`tdsim sweep`), read from its "
        "`sweep_summary.csv`; droop relative to the initial speed.", "",
        table(["study", "variant", "max droop %", "speed minimum rpm (cycle)", "final droop %",
               "recovered, time", "rack at stop (cycle)", "status"], rows)])

    # -------------------------------------------------------------- studies: findings
    B["findings"], pulsation = findings(S, computed, C)
    F.update(pulsation)

    # -------------------------------------------------------------- the 600 K explanation
    wt = S["wall_temperature"]
    lag, hot = wt.run("lagged_400_500K"), wt.run("fixed_600K")
    air_l, air_h = lag.at("trapped_air_mg_cyl1", 1), hot.at("trapped_air_mg_cyl1", 1)
    F["wall600_trapped_air"] = "%.0f against %.0f mg" % (air_h, air_l)
    F["wall600_trapped_air_drop"] = "%.0f %%" % (100 * (1 - air_h / air_l))
    F["wall600_tc_idle"] = "%s against %s rpm" % (thousands(hot.at("tc_rpm", 1)),
                                                 thousands(lag.at("tc_rpm", 1)))

    def afr_low(r):
        afr = r.series("afr")
        i = afr.index(min(afr))
        unburned = 100 - sum(r.at("burned_at_evo_pct_cyl%d" % k, i + 1) for k in range(1, 7)) / 6
        return afr[i], i + 1, unburned

    a_l, c_l, u_l = afr_low(lag)
    a_h, c_h, u_h = afr_low(hot)
    F["wall_lagged_afr_low"] = "%s in cycle %d" % (f(a_l, 1), c_l)
    F["wall_lagged_unburned"] = "%.0f %%" % u_l
    F["wall600_afr_low"] = f(a_h, 1)
    F["wall600_unburned"] = "%.0f %%" % u_h
    F["wall600_rack_max"] = f(wt.s("fixed_600K", "rack_max_mm"))
    C.append(("600 K: the rack does not reach its full-load stop",
              wt.s("fixed_600K", "rack_stop_cycle") < 0))
    C.append(("600 K: the turbocharger idles faster than with the lagged wall",
              hot.at("tc_rpm", 1) > lag.at("tc_rpm", 1)))
    C.append(("600 K: less trapped air at 10 % load", air_h < air_l))
    C.append(("the nominal ramp's lowest air-fuel ratio stays above stoichiometric",
              a_l > AFR_STOICH))
    C.append(("600 K: the lowest air-fuel ratio falls below stoichiometric", a_h < AFR_STOICH))
    d6, dl = wt.s("fixed_600K", "droop_max_pct"), wt.s("lagged_400_500K", "droop_max_pct")
    F["wall600_droop_delta"] = "%s percentage points (%s against %s %%)" % (f(d6 - dl), f(d6),
                                                                            f(dl))
    F["wall600_final_delta"] = "%s pp" % f(wt.s("fixed_600K", "droop_final_pct")
                                          - wt.s("lagged_400_500K", "droop_final_pct"))

    # -------------------------------------------------------------- x10 turbocharger inertia
    ti = S["turbo_inertia"]
    F["tc_idle_rpm"] = thousands(nom.at("tc_rpm", 1))
    F["tc10_droop"] = "%s against %s %%" % (f(ti.s("ten_times", "droop_max_pct"), 1),
                                           f(ti.s("nominal", "droop_max_pct"), 1))
    rs10 = ti.s("ten_times", "rack_stop_cycle")
    F["tc10_rack_stop"] = "never" if rs10 < 0 else "in cycle %d" % rs10
    C.append(("x10 inertia: recovered by the end of the run, the rack short of its stop",
              ti.s("ten_times", "recovered") == 1 and rs10 < 0))
    F["tc10_recovery"] = "%s against %s s" % (f(ti.s("ten_times", "recovery_time_s")),
                                              f(ti.s("nominal", "recovery_time_s")))

    # -------------------------------------------------------------- full-load curve
    fl = R["full_load"]
    rows = []
    for label in fl.labels:
        g = lambda c: fl.s(label, c)
        flags = (g("compressor_map_flags"), g("turbine_map_flags"))
        rows.append(["%.0f" % g("speed_rpm"), "%.0f" % g("brake_torque_Nm"), f(g("power_kW"), 1),
                     "%.0f" % g("bsfc_g_kWh"), f(g("boost_bar")), f(g("afr"), 1),
                     f(g("pmax_bar"), 1), "%.0f" % g("T_em_K"), thousands(g("tc_rpm")),
                     "inside" if flags == (0, 0) else "%d / %d" % flags])
    B["full_load"] = "\n".join([
        computed + " `tdsim sweep cases/full_load_curve.ini` (`sweep.mode = steady`), "
        "`sweep_summary.csv`.", "",
        table(["speed rpm", "torque N m", "power kW", "bsfc g/kWh", "boost bar", "AFR",
               "pmax bar", "T_em K", "turbocharger rpm", "maps (compressor / turbine flags)"],
              rows)])

    def at_speed(v):
        for label in fl.labels:
            if fl.s(label, "speed_rpm") == v:
                return label
        raise Missing("full_load_curve: no point at %g rpm" % v)

    t1250 = fl.s(at_speed(1250), "brake_torque_Nm")
    p1500 = fl.s(at_speed(1500), "power_kW")
    F["full_load_1250"] = "%.0f N m (%+.1f %%)" % (t1250, 100 * (t1250 / 1520 - 1))
    F["full_load_1500"] = "%.1f kW (%+.1f %%)" % (p1500, 100 * (p1500 / 236 - 1))
    tmax_label = max(fl.labels, key=lambda l: fl.s(l, "brake_torque_Nm"))
    F["full_load_tmax"] = "%.0f N m at %.0f rpm" % (fl.s(tmax_label, "brake_torque_Nm"),
                                                   fl.s(tmax_label, "speed_rpm"))
    F["fuel_10pct"] = f(nom.at("fuel_mg", 1), 0)
    F["fuel_75pct"] = f(nom.at("fuel_mg", len(nom.rows)), 0)

    # -------------------------------------------------------------- steady state
    st = R["steady"]

    def evals(x):
        return "%d (%s)" % (x["evals"], " + ".join("%d %s" % (n, p) for p, n in x["phases"]))

    def agree(a, b, col):
        va, vb = num(a["row"], col, a["where"]), num(b["row"], col, b["where"])
        return abs(va - vb) / abs(vb)

    rows = []
    tol_default = tol_text(registry()["steady"]["tol"])
    for key, what in (("nominal", "nominal, 10 %% load at 1180 rpm (adaptive, `steady.tol` %s)"
                       % tol_default),
                      ("full", "full load at 1317 rpm (fixed steps, `steady.tol` 1e-6)")):
        a, p = st[key + "_acc"], st[key + "_plain"]
        # the slow states (the brake torque is an output: the rack's difference within the
        # tolerance moves it by up to ~1e-3)
        worst = max(agree(a, p, c) for c in ("tc_rpm", "boost_bar", "p_exh_bar", "T_im_K",
                                               "T_em_K"))
        rows.append([what, evals(a), evals(p), sig(worst, 1)])
        C.append(("steady states accelerated and plain agree to 1e-3 (%s)" % key, worst < 1e-3))
    B["steady"] = "\n".join([
        computed + " `tdsim steady` with and without `--plain` (the full-load point: "
        "`cases/full_load_curve.ini --set operating.speed_rpm=1317 --set steady.tol=1e-6 --set "
        "solver.scheme=fixed`, with the sweep switched off).", "",
        table(["operating point", "cycle evaluations, accelerated", "plain relaxation",
               "largest relative difference of the slow states"], rows)])
    na, npl = st["nominal_acc"]["evals"], st["nominal_plain"]["evals"]
    F["steady_nominal_cmp"] = "%d against %d" % (na, npl)
    C.append(("the nominal point: the acceleration saves some cycle evaluations, not half of "
              "them", na < npl < 2 * na))
    C.append(("the accelerated search needs fewer cycle evaluations (full load)",
              st["full_acc"]["evals"] < st["full_plain"]["evals"]))


    # -------------------------------------------------------------- convergence
    cv = R["conv"]
    cols = [("T_em", "T_em_K"), ("T_exh cyl 1", "T_exh_K_cyl1"), ("fuel cyl 1", "fuel_mg_cyl1"),
            ("rack", "rack_mm"), ("air flow", "air_flow_kg_s"), ("turbocharger", "tc_rpm"),
            ("boost", "boost_bar"), ("pmax cyl 1", "pmax_bar_cyl1"),
            ("IMEP cyl 1", "imep_bar_cyl1"), ("speed", "speed_rpm")]
    rows = []
    for key, what in (("fixed_4th", "fixed ¼° (paper)"), ("fixed_8th", "fixed ⅛°"),
                      ("bs3", "ARKODE bs3 rtol 1e-4 (the former default)"),
                      ("adaptive", "RKC rtol 5e-5 (default)"),
                      ("adaptive_1e-5", "RKC rtol 1e-5")):
        rows.append([what] + ["%s %%" % sig(pct_dev(cv[key], cv["ref"], c)) for _, c in cols]
                    + ["%s %%" % f(cv[key].s("droop_max_pct"))])
    rows.append(["RK4 1/16° (the reference)"] + ["—"] * len(cols)
                + ["%s %%" % f(cv["ref"].s("droop_max_pct"))])
    ref_tol = float(REF_STEADY[0].split("=")[1])
    if not cv["ref"].s("steady_residual") <= ref_tol:
        raise Missing("the convergence reference's steady residual %g is above %g"
                      % (cv["ref"].s("steady_residual"), ref_tol))
    B["convergence"] = "\n".join([
        computed + " Largest deviation over the %s cycles of the nominal step from the 1/16 °CA "
        "RK4 reference (its steady state converged to `steady.tol` %s, so that each scheme's "
        "deviation includes its own steady-state search's offset and hardly any of the "
        "reference's), relative to the reference's largest value of the column; the last column "
        "is each run's own max droop." % (F["nominal_cycles"], tol_text(ref_tol)), "",
        table(["scheme"] + [c for c, _ in cols] + ["max droop"], rows)])
    C.append(("the paper's fixed step deviates more than the adaptive default (air flow)",
              pct_dev(cv["fixed_4th"], cv["ref"], "air_flow_kg_s")
              > 3 * pct_dev(cv["adaptive"], cv["ref"], "air_flow_kg_s")))
    F["orifice_095_air"] = "%s %%" % sig(pct_dev(cv["orifice_095"], cv["adaptive"],
                                                 "air_flow_kg_s"))
    C.append(("the adaptive default needs fewer RHS evaluations per cycle than the former default",
              R["bench"][0]["this"]["rhs"] < R["bench"][0]["baseline"]["rhs"]))

    # -------------------------------------------------------------- single cylinder
    sg = R["single"]
    fd = sg["fired"]

    def last(r, col):
        return r.at(col, len(r.rows))

    def worst_vs_ref(r, ref):
        """The largest relative deviation of r's last cycle from ref's over the columns that are
        not angles (those are compared in degrees) nor times."""
        a, b = r.rows[-1], ref.rows[-1]
        w, wc = 0.0, ""
        for col in b:
            if col in ("cycle", "t_s") or "deg" in col or col not in a:
                continue
            try:
                x, y = float(b[col]), float(a[col])
            except ValueError:
                continue
            if not (abs(x) > 1e-9) or x != x or y != y:
                continue
            if abs(y / x - 1) > w:
                w, wc = abs(y / x - 1), col
        return w, wc

    wa, ca = worst_vs_ref(fd, sg["fired_ref"])
    wf, cf = worst_vs_ref(sg["fired_fixed"], sg["fired_ref"])
    F["single_adaptive_ref"] = "%s %% (%s)" % (f(100 * wa, 3), ca)
    F["single_fixed_ref"] = "%s %% (%s)" % (f(100 * wf, 3), cf)
    F["single_pmax_angle"] = "%s° against %s°" % (f(last(fd, "pmax_angle_deg_cyl1"), 2),
                                                  f(last(sg["fired_ref"], "pmax_angle_deg_cyl1"), 2))
    C.append(("single cylinder: the adaptive default within 0.1 % of the 1/16 deg reference",
              wa < 1e-3))
    F["single_fired_periodic"] = "%d" % fd.s("periodic_after_cycles")
    F["single_fired_fixed_periodic"] = "%d" % sg["fired_fixed"].s("periodic_after_cycles")
    F["single_motored_periodic"] = "%d" % sg["motored"].s("periodic_after_cycles")
    F["comb_ign_delay"] = "%s ms" % f(last(fd, "ignition_delay_ms_cyl1"))
    F["comb_ca50"] = "%s°" % f(last(fd, "ca50_deg_cyl1"), 1)
    F["comb_10_90"] = "%.0f°" % last(fd, "burn_10_90_deg_cyl1")
    F["comb_burned_evo"] = "%s %%" % f(last(fd, "burned_at_evo_pct_cyl1"), 1)
    F["comb_imep"] = "%s bar" % f(last(fd, "imep_bar_cyl1"))
    F["comb_pmax"] = "%s bar at %s°" % (f(last(fd, "pmax_bar_cyl1"), 1),
                                         f(last(fd, "pmax_angle_deg_cyl1"), 1))
    C.append(("single cylinder: ignition delay within 1-2 ms",
              1 <= last(fd, "ignition_delay_ms_cyl1") <= 2))
    C.append(("single cylinder: 10-90 % burn within 30-70 deg",
              30 <= last(fd, "burn_10_90_deg_cyl1") <= 70))
    C.append(("single cylinder: >= 98 % burned by EVO", last(fd, "burned_at_evo_pct_cyl1") >= 98))

    # -------------------------------------------------------------- the shipped DI engine
    engine_tv1(R["tv1"], computed, B, F, C)

    # -------------------------------------------------------------- speed
    bench = R["bench"]
    best = max(bench, key=lambda b: b["this"]["rtf_total"])
    rows = []
    for key, what in (("baseline", "former default: ARKODE bs3, rtol 1e-4, atol 1e-6, "
                                   "steady tol 1e-4"),
                      ("this", "default: RKC, rtol 5e-5, atol 1e-5, steady tol 2e-4")):
        x = best[key]
        lo = min(b[key]["rtf_total"] for b in bench)
        hi = max(b[key]["rtf_total"] for b in bench)
        rows.append([what, "%s× (%s–%s)" % (f(x["rtf_total"], 1), f(lo, 1), f(hi, 1)),
                     "%s×" % f(x["rtf"], 1), "%d" % x["steady"], "%s ms" % f(x["ms"], 1),
                     "%d / %d" % (x["steps"], x["rhs"]), "%s µs" % f(x["rhs_us"]),
                     "%s %%" % f(x["share"], 0)])
    sb = R["single_bench"]
    dv, sd, sw = best["dev"], best["steady"], best["sweep"]
    B["bench"] = "\n".join([
        measured("; `make bench` twice, the faster run shown (in each, the fastest of three "
                 "runs of either method), the range of the end-to-end real-time factor over the "
                 "two in brackets"), "",
        table(["nominal step (80 cycles)", "real-time factor end to end", "transient only",
               "steady-state evaluations", "per cycle", "steps / RHS per cycle",
               "RHS cost (%d cylinders)" % best["this"]["ncyl"], "RHS share"], rows), "",
        "* Speed-up in the same process: %s× end to end, %s× the transient (the median of %d "
        "pairs of runs taken in turn; end to end %s–%s×)."
        % (f(best["speedup_total"]), f(best["speedup_transient"]), best["speedup_pairs"],
           f(best["speedup_lo"]), f(best["speedup_hi"])),
        "* Largest deviation of the per-cycle outputs from a 1/16 °CA RK4 reference whose steady "
        "state is converged to %s (%d cycle evaluations, residual %.2g): %s %% (%s, "
        "cycle %d); events located between integrator points: %s° (%s), %s ms (%s)."
        % (tol_text(dv["ref_tol"]), dv["ref_evals"], dv["ref_residual"], f(dv["pct"], 3),
           dv["col"], dv["cycle"], f(dv["deg"], 2), dv["deg_col"], f(dv["ms"], 3),
           dv["ms_col"]),
        "* Steady state of the nominal point: %d cycle evaluations cold, %d warm (from the state "
        "at %s), %d by plain relaxation." % (sd["cold"], sd["warm"], sd["from"], sd["plain"]),
        "* The single cylinder, fired, as shipped: %d cycles per second (%s ms a cycle)."
        % (best["single_cps"], f(best["single"]["ms"], 2)),
        "* A sweep of four like variants: %s s on 1 thread, %s s on 2: %s×; two independent "
        "1-thread runs of the same sweep at once get %s× on this machine (what its two cores "
        "give two processes)."
        % (f(sw[0]), f(sw[1]), f(sw[2]), f(sw[3])),
        "* Peak resident memory: %s MB at 100 cycles, %s MB at 1000 cycles."
        % (f(R["rss"][100] / 1024, 1), f(R["rss"][1000] / 1024, 1)),
        "* The single cylinder per cycle (`cases/single_cylinder_*.ini`, fixed / adaptive "
        "scheme): motored %s / %s ms, fired %s / %s ms."
        % (f(sb[("motored", "fixed")]["ms"], 1), f(sb[("motored", "adaptive")]["ms"], 1),
           f(sb[("fired", "fixed")]["ms"], 1), f(sb[("fired", "adaptive")]["ms"], 1))])

    sa = R["steps"]
    near = sum(w[6] for w in sa["windows"] if w[0] >= 90 or w[1] <= 10)
    far = sum(w[6] for w in sa["windows"] if 30 <= w[0] and w[1] <= 90)
    C.append(("the step anatomy's steps are the solver's (%d against %d)"
              % (sa["accepted"], sa["counted"]), sa["accepted"] == sa["counted"]))
    C.append(("more than half of the nominal step's RHS evaluations fall in the 40 deg around "
              "a firing TDC (%.1f %%)" % near, near > 50))
    C.append(("the 60 deg in the middle of the firing interval take less than a third of them "
              "(%.1f %%)" % far, far < 100 / 3))
    mid_h = min(w[5] for w in sa["windows"] if 30 <= w[0] and w[1] <= 90)
    C.append(("the middle of the firing interval steps at no less than 3/4 of max_step_deg = 2 "
              "(its smallest mean step %.3f deg)" % mid_h, mid_h >= 1.5))
    base = best["this"]
    krows = [["the default (rtol 5e-5, atol_scale 1e-5)", "%d / %d" % (base["steps"], base["rhs"]),
              "100 %", "%s %% (%s)" % (f(best["dev"]["pct"], 3), best["dev"]["col"])]]
    for key, val, kb, kd in R["knobs"]:
        krows.append(["`%s = %s`" % (key, val), "%d / %d" % (kb["steps"], kb["rhs"]),
                      "%s %%" % f(100.0 * kb["rhs"] / base["rhs"], 0),
                      "%s %% (%s)" % (f(kd["pct"], 3), kd["col"])])
    B["knobs"] = "\n".join([computed, "", table(["nominal step, 80 cycles", "steps / RHS per cycle",
                                                 "RHS against the default",
                                                 "largest deviation from the 1/16° reference"],
                                                krows)])
    worst = max(100.0 * kb["rhs"] / base["rhs"] for _, _, kb, _ in R["knobs"])
    least = min(100.0 * kb["rhs"] / base["rhs"] for _, _, kb, _ in R["knobs"])
    ten = [kb for key, val, kb, _ in R["knobs"] if key == "solver.rtol" and val == "5e-4"]
    C.append(("a tolerance ten times looser saves less than a quarter of the RHS evaluations "
              "(%.0f %% left)" % (100.0 * ten[0]["rhs"] / base["rhs"]),
              ten and 100.0 * ten[0]["rhs"] / base["rhs"] > 75))
    C.append(("no looser setting in the table keeps under the 0.1 % deviation (as printed, to "
              "three decimals), the default does",
              best["dev"]["pct"] < 0.1 and all(kd["pct"] >= 0.1 for _, _, _, kd in R["knobs"])))
    F["knob_dev_least"] = f(min(kd["pct"] for _, _, _, kd in R["knobs"]), 3)
    F["knob_rhs_least"] = f(least, 0)
    F["knob_rhs_most"] = f(worst, 0)
    F["steps_near_tdc"] = f(near, 0)
    F["steps_middle"] = f(far, 0)
    # where the default steady search stops: its brake torque against the converged fixed point
    st = R["steady"]
    t_def = float(st["nominal_acc"]["row"]["brake_torque_Nm"])
    t_fix = float(st["nominal_tight"]["row"]["brake_torque_Nm"])
    F["steady_stop_torque"] = "%.2g" % (100 * abs(t_def - t_fix) / abs(t_fix))
    F["steady_tol_default"] = tol_text(registry()["steady"]["tol"])
    F["ref_steady_tol"] = tol_text(best["dev"]["ref_tol"])
    gx, fire = sa["held"][0], sa["held"][1]
    top = sa["kinds"][0]
    F["steps_held_gx"] = f(gx, 0)
    F["steps_held_fire"] = f(fire, 0)
    F["steps_top_state"] = top[0]
    F["steps_top_where"] = "%d–%d°" % (top[2], top[3])
    F["steps_top_per_cycle"] = f(top[1], 0)
    C.append(("a cylinder within 60 deg before to 30 after its gas-exchange TDC holds more than a "
              "quarter of the steps (%.1f %%), one within 60 deg of its firing TDC more than a "
              "third (%.1f %%)" % (gx, fire), gx > 25 and fire > 100 / 3))
    C.append(("the state holding the most steps is the prechamber mass, most of them at the end "
              "of its cylinder's exhaust stroke (%s, %d-%d deg)" % (top[0], top[2], top[3]),
              top[0] == "m_pc" and 300 <= top[2] and top[3] <= 390))
    B["steps"] = "\n".join([
        computed, "", "```", "$ tdsim bench cases/load_step_10_75.ini --steps", "..."]
        + sa["lines"] + ["```"])

    # -------------------------------------------------------------- regression guard
    ga, gt = R["golden"]["at"], R["golden"]["tight"]
    moves = {}
    for col in ga.rows[0]:
        if col in ("cycle", "t_s") or "_deg_cyl" in col or col.startswith("ignition_delay_ms"):
            continue
        a, b = ga.series(col), gt.series(col)
        big = max(abs(x) for x in b)
        if big > 0:
            moves[col] = max(abs(x - y) / max(abs(y), big) for x, y in zip(a, b))
    other = max(v for k, v in moves.items() if k != "accel_rad_s2")
    other_col = max((v, k) for k, v in moves.items() if k != "accel_rad_s2")[1]
    accel = moves["accel_rad_s2"]
    F["golden_move_other"] = "%.1e" % other
    F["golden_move_other_col"] = other_col
    F["golden_move_accel"] = "%.1e" % accel
    C.append(("at the guard's rtol 1e-6 every column but the crank acceleration moves by less than "
              "a quarter of its 1e-3 tolerance against rtol 1e-8 (%.2e, %s)" % (other, other_col),
              other < 0.25e-3))
    C.append(("the crank acceleration moves by less than half its own 5e-3 tolerance (%.2e)"
              % accel, accel < 2.5e-3))

    # -------------------------------------------------------------- tests
    t = R["tests"]
    slow = sorted(t["per"], key=lambda x: -x[1])[:3]
    B["tests"] = measured() + (
        " `make check` (already built): %d test binaries, the fuzz smoke pass and the comparison "
        "with a portable build in %.0f s; "
        "the slowest: %s." % (t["binaries"], t["wall"],
                              ", ".join("`%s` %d s" % (n, s_) for n, s_ in slow)))

    # -------------------------------------------------------------- columns
    B["cycles_columns"] = "\n".join([
        "*Generated by `make readme-figures` from the column table of `src/run/record.c`, and "
        "checked against the header of a run's cycles.csv.*", "",
        table(["column", "unit", "meaning"],
              [["`cycle`", "1", "engine cycle number (1 = first reported)"]]
              + [["`%s`" % n, md_escape(u), md_escape(m)] for n, u, m in eng]
              + [["`%s_cylK`" % n, md_escape(u), md_escape(m)] for n, u, m in cyl])])
    B["summary_columns"] = "\n".join([
        "*Generated by `make readme-figures` from the column table of `src/run/record.c`, and "
        "checked against a run's summary.csv.*", "",
        table(["column", "unit", "meaning"],
              [["`%s`" % n, md_escape(u), md_escape(m)] for n, u, m in summ])])

    # -------------------------------------------------------------- data/maps/README.md
    idle = st["nominal_acc"]
    cols = ("air_flow_kg_s", "boost_bar", "p_exh_bar", "T_em_K", "tc_rpm", "compressor_power_kW",
            "turbine_power_kW", "compressor_map_flags", "turbine_map_flags")

    def map_row(what, get):
        v = [get(c) for c in cols]
        return [what, f(v[0], 3), f(v[1]), f(v[2]), "%.0f" % v[3], thousands(v[4]),
                "%s / %s" % (f(v[5], 1), f(v[6], 1)),
                "inside" if v[7] == 0 and v[8] == 0 else "flags %d / %d" % (v[7], v[8])]

    rows = [map_row("full load %.0f rpm" % fl.s(l, "speed_rpm"), lambda c, l=l: fl.s(l, c))
            for l in (at_speed(1000), at_speed(1250), at_speed(1500))]
    rows.append(map_row("10 % load 1180 rpm (steady state of the nominal case)",
                        lambda c: num(idle["row"], c, idle["where"])))
    n_last = len(nom.rows)
    rows.append(map_row("75 %% load, %.0f rpm (cycle %d of the nominal step)"
                        % (nom.at("speed_rpm", n_last), n_last), lambda c: nom.at(c, n_last)))
    B["maps_matched"] = "\n".join([
        computed + " Steady states: `sweep_summary.csv` of the full-load curve, `steady.csv` of "
        "`tdsim steady cases/load_step_10_75.ini`; the last cycle of the nominal step's "
        "cycles.csv.", "",
        table(["point", "air flow kg/s", "boost bar", "p_exh bar", "T_em K", "turbocharger rpm",
               "compressor / turbine power kW", "map region"], rows)])
    l15 = at_speed(1500)
    F["maps_fl1500_point"] = "%s kg/s and %s rpm" % (f(fl.s(l15, "air_flow_kg_s")),
                                                     thousands(fl.s(l15, "tc_rpm")))
    F["maps_idle_tem"] = "%.0f K" % num(idle["row"], "T_em_K", idle["where"])
    F["maps_idle_tc"] = "%s rpm" % thousands(num(idle["row"], "tc_rpm", idle["where"]))
    outside = []
    for study, sw in S.items():
        for label in sw.labels:
            r_ = sw.run(label)
            if any(r_.series("compressor_map_flags")) or any(r_.series("turbine_map_flags")):
                outside.append("%s/%s" % (study, label))
    for label in fl.labels:
        if fl.s(label, "compressor_map_flags") or fl.s(label, "turbine_map_flags"):
            outside.append("full_load_curve/%s" % label)
    C.append(("every study variant and full-load point runs inside both maps (outside: %s)"
              % (", ".join(outside) or "none"), not outside))

    # -------------------------------------------------------------- the library example
    lib = R["library"]
    B["library_output"] = "\n".join([
        "*Its output, by `make readme-figures` (%s), which compiles it with the project's flags:*"
        % now, "", "```", lib["out"].rstrip("\n"), "```"])

    # -------------------------------------------------------------- calibration
    cb, cf = calibration_blocks(R["calibration"], C, measured)
    B.update(cb)
    F.update(cf)
    db, df = diagnosis_blocks(R["diagnosis"], C, measured)
    B.update(db)
    F.update(df)
    return B, F, C


TV1_DISP_M3 = math.pi / 4 * 0.0875 ** 2 * 0.110  # the data sheet's 661 cc
TV1_RATED_KW = 5.2                               # the data sheet's rated power at 1500 rpm


def engine_tv1(T, computed, B, F, C):
    """The Kirloskar TV1's motored and fired cases against the published figures."""
    fi, mo = T["fired"], T["motored"]

    def last(r, col):
        return r.at(col, len(r.rows))

    rated_bmep = TV1_RATED_KW * 1e3 * 120 / (1500 * TV1_DISP_M3) / 1e5
    fmep = {k: last(r, "friction_torque_Nm") * 4 * math.pi / TV1_DISP_M3 / 1e5
            for k, r in (("f", fi), ("m", mo))}
    air_mg = 1.013e5 * TV1_DISP_M3 / (287.05 * 300) * 1e6  # the cylinder's volume of test-cell air
    bte = 3600 / (last(fi, "bsfc_g_kWh") * 42.5) * 100
    rows = [
        ["brake power, kW", f(last(mo, "power_kW")), f(last(fi, "power_kW")),
         "%s (rated, data sheet)" % f(TV1_RATED_KW, 1)],
        ["bmep, bar", f(last(mo, "bmep_bar")), f(last(fi, "bmep_bar")),
         "%s (from the rated power)" % f(rated_bmep)],
        ["brake efficiency, %", "—", f(bte, 1), "28–32 at full load (literature)"],
        ["bsfc, g/kWh", "—", "%.0f" % last(fi, "bsfc_g_kWh"), "—"],
        ["net IMEP, bar", f(last(mo, "imep_bar")), f(last(fi, "imep_bar")), "—"],
        ["FMEP (Chen–Flynn defaults), bar", f(fmep["m"]), f(fmep["f"]), "—"],
        ["peak pressure, bar (angle)",
         "%s (%s°)" % (f(last(mo, "pmax_bar"), 1), f(last(mo, "pmax_angle_deg_cyl1"), 1)),
         "%s (%s°)" % (f(last(fi, "pmax_bar"), 1), f(last(fi, "pmax_angle_deg_cyl1"), 1)),
         "about 70 fired at full load (literature, 60–75)"],
        ["trapped air, mg (volumetric efficiency)",
         "%.0f (%.0f %%)" % (last(mo, "trapped_air_mg_cyl1"),
                            100 * last(mo, "trapped_air_mg_cyl1") / air_mg),
         "%.0f (%.0f %%)" % (last(fi, "trapped_air_mg_cyl1"),
                            100 * last(fi, "trapped_air_mg_cyl1") / air_mg), "—"],
        ["air–fuel ratio", "—", f(last(fi, "afr"), 1), "—"],
        ["exhaust valve gas temperature, K", "%.0f" % last(mo, "T_exh_K"),
         "%.0f" % last(fi, "T_exh_K"), "—"],
        ["ignition delay, ms (deg)", "—",
         "%s (%s)" % (f(last(fi, "ignition_delay_ms_cyl1")),
                      f(last(fi, "ignition_delay_ms_cyl1") * 1e-3 * 1500 * 6, 1)),
         "about 11° after the 23° bTDC timing (literature; the DI defaults' target)"],
        ["CA50, deg aTDC / 10–90 % burn, deg", "—",
         "%s / %.0f" % (f(last(fi, "ca50_deg_cyl1"), 1), last(fi, "burn_10_90_deg_cyl1")),
         "—"],
        ["burned by EVO, %", "—", f(last(fi, "burned_at_evo_pct_cyl1"), 1), "—"],
    ]
    B["engine_tv1"] = "\n".join([
        computed + " The last cycle of `tdsim run cases/kirloskar_tv1_motored.ini` and "
        "`cases/kirloskar_tv1_fired.ini` (cycles.csv; FMEP from `friction_torque_Nm`, the "
        "efficiency on the LHV of 42.5 MJ/kg).", "",
        table(["quantity", "tdsim motored", "tdsim fired", "published"], rows)])
    F["tv1_power"] = "%s kW (%+.1f %%)" % (f(last(fi, "power_kW")),
                                            100 * (last(fi, "power_kW") / TV1_RATED_KW - 1))
    F["tv1_pmax"] = "%s bar" % f(last(fi, "pmax_bar"), 1)
    F["tv1_motored_pmax"] = "%s bar" % f(last(mo, "pmax_bar"), 1)
    F["tv1_periodic"] = "%d and %d" % (mo.s("periodic_after_cycles"),
                                       fi.s("periodic_after_cycles"))
    C.append(("TV1 fired: brake power within 10 % of the data sheet's 5.2 kW",
              abs(last(fi, "power_kW") / TV1_RATED_KW - 1) < 0.10))
    C.append(("TV1 fired: the peak pressure above the literature's 60-75 bar",
              last(fi, "pmax_bar") > 75))
    C.append(("TV1 fired: ignition delay 1-1.5 ms (the DI defaults' target)",
              1 <= last(fi, "ignition_delay_ms_cyl1") <= 1.5))
    C.append(("TV1 fired: 10-90 % burn within 40-60 deg, >= 98 % burned by EVO",
              40 <= last(fi, "burn_10_90_deg_cyl1") <= 60
              and last(fi, "burned_at_evo_pct_cyl1") >= 98))
    C.append(("TV1 fired: brake efficiency above the literature's 28-32 %", bte > 32))


def findings(S, computed, C):
    """The paper's findings, each with the proxy of tests/test_studies.c and the figures; the
    verdict is computed from the same proxy.  Returns the block and the inline pulsation
    figures."""
    rows = []

    def row(finding, proxy, figs, ok, expected):
        if ok != expected:
            C.append(("finding '%s' is %s (the README's text says %s)"
                      % (finding, "reproduced" if ok else "not reproduced",
                         "it is" if expected else "it is not"), False))
        rows.append([finding, proxy, figs, "yes" if ok else "**no**"])

    lt, tm, ti = S["load_type"], S["load_time"], S["turbo_inertia"]
    fp, wt, ev = S["faulty_pump"], S["wall_temperature"], S["exhaust_volume"]
    el, ac = S["exhaust_layout"], S["aftercooler"]

    d = [lt.s(v, "droop_max_pct") for v in ("rigid", "linear", "quadratic")]
    r = [lt.s(v, "recovery_time_s", True) for v in ("rigid", "linear", "quadratic")]
    fr, fq = lt.s("rigid", "droop_final_pct"), lt.s("quadratic", "droop_final_pct")
    row("speed-dependent loads settle faster and with less droop than rigid load (Fig. 4)",
        "max droop and recovery time ordered rigid > linear > quadratic; final droop rigid > "
        "quadratic",
        "max droop %s / %s / %s %%, recovery %s / %s / %s s, final droop %s / %s %%"
        % tuple([f(x) for x in d] + [f(x) for x in r] + [f(fr), f(fq)]),
        d[0] > d[1] > d[2] and r[0] > r[1] > r[2] and fr > fq, True)

    stop, stall = lt.s("rigid_900pct", "rack_stop_cycle"), lt.s("rigid_900pct", "stall_cycle")
    row("900 % rigid: the rack reaches its stop (≈ 17 cycles) and the engine stalls (Fig. 4)",
        "status stalled; the rack at its stop between cycles 8 and 30, before the stall",
        "rack at its stop in cycle %d, stall in cycle %d" % (stop, stall),
        lt.row("rigid_900pct")["status"] == "stalled" and 8 <= stop <= 30 and stall > stop, True)

    lab = ("instant", "1.3s", "3s")
    d = [tm.s(v, "droop_max_pct") for v in lab]
    c = [tm.s(v, "speed_min_cycle") for v in lab]
    fd = [tm.s(v, "droop_final_pct") for v in lab]
    row("instant load: largest droop, earliest speed minimum (≈ 10th against ≈ 35th cycle for "
        "3 s), nearly equal final droop (Fig. 5)",
        "max droop instant > 1.3 s > 3 s, minimum cycle instant < 1.3 s < 3 s, instant's by "
        "cycle 12, 3 s's after cycle 25; final droops within 0.1 percentage point",
        "max droop %s / %s / %s %%, minimum in cycle %d / %d / %d, final droop %s / %s / %s %%"
        % tuple([f(x) for x in d] + [int(x) for x in c] + [f(x) for x in fd]),
        d[0] > d[1] > d[2] and c[0] < c[1] < c[2] and c[0] <= 12 and c[2] >= 25
        and abs(fd[0] - fd[1]) <= 0.1 and abs(fd[2] - fd[1]) <= 0.1, True)

    falls = {"instant": fall_after_minimum(tm.run("instant").series("speed_rpm")),
             "one_fifth": fall_after_minimum(ti.run("one_fifth").series("speed_rpm")),
             "very_small": fall_after_minimum(ev.run("very_small").series("speed_rpm"))}
    n0 = tm.s("instant", "speed_initial_rpm")
    pulsating = any(x > 0.005 * n0 for x in falls.values())
    row("instant load, ×1/5 turbocharger inertia and a very small exhaust manifold: pulsating "
        "recovery (Figs. 5, 6, 9)",
        "not a test; here: after its minimum the speed falls back by more than 0.5 % of the "
        "initial speed",
        "after the minimum the speed falls back by at most %s / %s / %s rpm"
        % tuple(f(falls[k], 1) for k in ("instant", "one_fifth", "very_small")),
        pulsating, False)

    nom, big = ti.run("nominal"), ti.run("ten_times")
    tn, tb = nom.series("tc_rpm"), big.series("tc_rpm")
    bn, bb = nom.at("boost_bar", 20), big.at("boost_bar", 20)
    gn, gb = tn[19] - tn[0], tb[19] - tb[0]
    d5, d1, d10 = (ti.s(v, "droop_max_pct") for v in ("one_fifth", "nominal", "ten_times"))
    n1, n10 = ti.s("nominal", "speed_min_rpm"), ti.s("ten_times", "speed_min_rpm")
    dn, dt = abs(n10 - n1) / n1, abs(tb[19] - tn[19]) / tn[19]
    row("×10 turbocharger inertia: clearly slower boost and turbocharger speed, small "
        "differences in engine speed (Fig. 6)",
        "by cycle 20 the ×10 turbocharger gains less than half the nominal one's speed and its "
        "boost is lower; the lowest engine speeds differ (relatively) by less than a tenth of "
        "the turbocharger speeds at cycle 20; max droop ×1/5 within 1 pp of ×1, ×10 larger",
        "turbocharger gain by cycle 20 %s against %s rpm, boost %s / %s bar; lowest engine speed "
        "%s %% apart, turbocharger speed %s %%; max droop ×1/5 / ×1 / ×10 %s / %s / %s %%"
        % (thousands(gb), thousands(gn), f(bb, 3), f(bn, 3), f(100 * dn), f(100 * dt, 1),
           f(d5), f(d1), f(d10)),
        gb < 0.5 * gn and bb < bn and abs(d5 - d1) <= 1 and d10 > d1 and dn < 0.1 * dt, True)

    b200 = fp.run("delayed_200").series("bsfc_g_kWh_cyl3")[:3]
    b154 = fp.run("nominal_154").series("bsfc_g_kWh_cyl3")[:3]
    d = [fp.s(v, "droop_max_pct") for v in ("nominal_154", "delayed_180", "delayed_200")]
    row("cylinder 3 at 200 °CA is motored in the early cycles, the droop grows notably, 180 °CA "
        "in between (Fig. 7)",
        "cylinder 3's bsfc (fuel / (indicated − friction work)) negative in cycles 1–3 at "
        "200 °CA, positive at 154; max droop > 0.5 pp larger at 200, between at 180",
        "cylinder 3 bsfc in cycles 1–3 %s g/kWh at 200 °CA; max droop 154 / 180 / 200: "
        "%s / %s / %s %%" % (" / ".join("%.0f" % x for x in b200), f(d[0]), f(d[1]), f(d[2])),
        all(x < 0 for x in b200) and all(x > 0 for x in b154) and d[2] > d[0] + 0.5
        and d[0] < d[1] < d[2], True)

    a = wt.run("fixed_400K").series("speed_rpm")[:15]
    b = wt.run("lagged_400_500K").series("speed_rpm")[:15]
    worst = max(abs(x - y) / y for x, y in zip(a, b))
    row("fixed 400 K and the lagged wall temperature coincide until cycle 15 (Fig. 8)",
        "mean speeds of cycles 1–15 within 0.05 %",
        "within %s %%" % sig(100 * worst, 1), len(a) == 15 and worst < 5e-4, True)

    lag, hot = wt.run("lagged_400_500K"), wt.run("fixed_600K")
    d6, dl = wt.s("fixed_600K", "droop_max_pct"), wt.s("lagged_400_500K", "droop_max_pct")
    f6, flg = wt.s("fixed_600K", "droop_final_pct"), wt.s("lagged_400_500K", "droop_final_pct")
    air6, airl = hot.at("trapped_air_mg_cyl1", 1), lag.at("trapped_air_mg_cyl1", 1)
    min6, minl = min(hot.series("afr")), min(lag.series("afr"))
    mech = air6 < 0.95 * airl and min6 < minl and min6 < AFR_STOICH and abs(f6 - flg) <= 0.2
    row("600 K walls change the speed response only slightly (Fig. 8)",
        "max droop larger by less than 0.5 pp; and the mechanism: trapped air at 10 % load < 95 % "
        "of the lagged wall's, lowest air–fuel ratio lower and below stoichiometric, final droops "
        "within 0.2 pp",
        "max droop %s against %s %% (+%s pp), final droop %+.2f pp; trapped air %.0f / %.0f mg; "
        "lowest air–fuel ratio %s / %s" % (f(d6), f(dl), f(d6 - dl), f6 - flg, air6, airl,
                                          f(min6, 1), f(minl, 1)),
        mech and dl < d6 < dl + 0.5, True)

    n, l, v = (ev.run(x).series("tc_rpm") for x in ("nominal", "large", "very_small"))
    sn, sl = ev.run("nominal").series("speed_rpm"), ev.run("large").series("speed_rpm")
    bl, bnm = ev.s("large", "boost_final_bar"), ev.s("nominal", "boost_final_bar")
    recovery_note = ""
    if ev.s("large", "recovered") == 1 and ev.s("nominal", "recovered") == 1:
        rl_, rn_ = ev.s("large", "recovery_time_s"), ev.s("nominal", "recovery_time_s")
        if rl_ <= rn_:  # the recovery time measures the settling toward each run's own end
            recovery_note = ("; the recovery time does not show it (%s against %s s: the large "
                             "manifold's speed settles sooner, near a lower final speed)"
                             % (f(rl_), f(rn_)))
    row("a large exhaust manifold slows the turbocharger and the recovery (Fig. 9)",
        "turbocharger speed at cycle 30 large < nominal < very small; final boost lower with "
        "the large manifold; its engine speed lower in every cycle from 30 on",
        "turbocharger at cycle 30 %s / %s / %s rpm (large / nominal / very small); final boost "
        "%s / %s bar; final speed %s / %s rpm%s"
        % (thousands(l[29]), thousands(n[29]), thousands(v[29]), f(bl, 3), f(bnm, 3),
           f(sl[-1], 1), f(sn[-1], 1), recovery_note),
        l[29] < n[29] < v[29] and bl < bnm and all(x < y for x, y in zip(sl[29:], sn[29:])), True)

    s1, t2 = el.run("layout_single"), el.run("layout_twin")
    bs, bt = s1.series("boost_bar"), t2.series("boost_bar")
    ws, wt2 = s1.series("tc_rpm"), t2.series("tc_rpm")
    deficit = max(0.0, max(x - y for x, y in zip(bs[5:20], bt[5:20])))
    ramp_note = ("up to %s bar lower in cycles 6–20 (its engine recovers sooner and draws more "
                 "air)" % f(deficit, 3)) if deficit >= 0.0005 else "not lower in cycles 6–20"
    row("the twin entry gives a faster boost response (Fig. 10)",
        "turbocharger faster with the twin entry in every cycle from 8 on, boost higher from "
        "cycle 25 on",
        "boost at cycle 30 %s / %s bar (twin / single), %s; turbocharger at cycle 15 %s / %s "
        "rpm" % (f(bt[29], 3), f(bs[29], 3), ramp_note, thousands(wt2[14]), thousands(ws[14])),
        all(x > y for x, y in zip(wt2[7:], ws[7:]))
        and all(x > y for x, y in zip(bt[24:], bs[24:])),
        True)

    lo, hi = ac.s("low", "droop_max_pct"), ac.s("high", "droop_max_pct")
    sl_, sh_ = ac.s("low", "speed_final_rpm"), ac.s("high", "speed_final_rpm")
    row("the aftercooler effectiveness barely changes the speed response (Fig. 11)",
        "max droops of low and high effectiveness within 0.1 pp, final speeds within 0.1 %",
        "max droop %s / %s %%, final speed %s / %s rpm" % (f(lo), f(hi), f(sl_, 1), f(sh_, 1)),
        abs(lo - hi) <= 0.1 and abs(sl_ / sh_ - 1) <= 1e-3, True)

    ramp = tm.run("1.3s")
    f1, f4 = ramp.series("fuel_mg_cyl1")[:30], ramp.series("fuel_mg_cyl4")[:30]
    diffs = [y / x - 1 for x, y in zip(f1, f4)]
    worst = max(diffs)
    i = diffs.index(worst)
    row("the first and the last cylinder in firing order differ in fuel within a cycle (up to "
        "≈ 10 %, Fig. 1)",
        "largest difference (cylinder 4 against 1) during the first 30 cycles of the nominal "
        "ramp above 5 % and below 25 %",
        "%s %% in cycle %d (cylinder 1: %.0f mg)" % (f(100 * worst, 1), i + 1, f1[i]),
        0.05 < worst < 0.25, True)

    block = "\n".join([
        computed + " The proxy of each finding is the one `tests/test_studies.c` asserts "
        "(its comments give the reasons); the verdict is that proxy evaluated on the runs above.",
        "", table(["finding (Rakopoulos et al.)", "proxy", "tdsim", "reproduced?"], rows)])
    inline = {"pulse_instant": f(falls["instant"], 1)}
    return block, inline


# ------------------------------------------------------------------------------ calibration


def example_block(name):
    """The text of the README's fenced block between <!-- example:NAME begin/end -->."""
    with open(README) as fh:
        text = fh.read()
    m = re.search(r"<!-- example:%s begin -->\s*```\w*\n(.*?)```\s*<!-- example:%s end -->"
                  % (name, name), text, re.S)
    if not m:
        raise Missing("README.md: no block between <!-- example:%s begin/end -->" % name)
    return m.group(1)


def calibration_runs():
    """The walk of "Calibrating against test-bed data": combustion from the traces, the README's
    chained case (friction on top), the comparison of the calibrated engine."""
    base = os.path.join(OUT, "calibrate_combustion")
    comb = os.path.join(base, "calibrate")
    eng = os.path.join(OUT, "calibrate_engine", "calibrate")
    os.makedirs(base, exist_ok=True)
    c_out, _, c_wall, _ = tdsim(["calibrate", "cases/calibrate_combustion.ini", "--out", comb,
                                 "-j", "2", "--no-plots", "--quiet"], "calibrate_combustion",
                                [os.path.join(comb, "parameters.csv")])
    with open(os.path.join(base, "engine.ini"), "w") as fh:
        fh.write(example_block("calibrate_engine"))
    e_out, _, e_wall, _ = tdsim(["calibrate", os.path.join(base, "engine.ini"), "--out", eng,
                                 "-j", "2", "--no-plots", "--quiet"], "calibrate_engine",
                                [os.path.join(eng, "parameters.csv")])
    a_out, _, _, _ = tdsim(["compare", os.path.join(eng, "calibrated.ini"), "--out",
                            os.path.join(OUT, "calibrate_engine", "compare"), "--no-plots",
                            "--quiet"], "calibrate_after")
    b_out, _, _, _ = tdsim(["compare", "cases/compare_testbed.ini", "--out",
                            os.path.join(OUT, "calibrate_engine", "compare_before"),
                            "--no-plots", "--quiet"], "calibrate_before")
    t_sets = [a for k, v in sorted(testbed_truth().items()) for a in ("--set", "%s=%r" % (k, v))]
    t_out, _, _, _ = tdsim(["compare", "cases/compare_testbed.ini", "--out",
                            os.path.join(OUT, "calibrate_engine", "compare_truth"), "--no-plots",
                            "--quiet"] + t_sets, "calibrate_truth")
    return {"comb_out": c_out, "eng_out": e_out, "after": a_out, "before": b_out, "truth": t_out,
            "comb": read_csv(os.path.join(comb, "parameters.csv")),
            "eng": read_csv(os.path.join(eng, "parameters.csv")),
            "comb_corr": read_csv(os.path.join(comb, "correlation.csv")),
            "eng_corr": read_csv(os.path.join(eng, "correlation.csv")),
            "walls": (c_wall, e_wall)}


def testbed_truth():
    """The true constants of the engine on the test bed: scripts/gen_testbed.py's TRUE."""
    with open("scripts/gen_testbed.py") as fh:
        text = fh.read()
    m = re.search(r"^TRUE = \[(.*?)^\]", text, re.S | re.M)
    if not m:
        raise Missing("scripts/gen_testbed.py: no TRUE = [...]")
    return {k: float(v) for k, v in re.findall(r'"([\w.]+)=([-\d.eE+]+)"', m.group(1))}


def chi2_dof(out, what):
    m = re.search(r"chi2/dof ([\d.]+)", out)
    if not m:
        raise Missing("%s: no chi2/dof in its output" % what)
    return float(m.group(1))


def calibration_blocks(K, C, measured):
    """The blocks and inline figures of "Calibrating against test-bed data", and the claims its
    text makes."""
    B, F = {}, {}
    for name, key in (("calibrate_combustion", "comb_out"), ("calibrate_engine", "eng_out")):
        B[name] = "\n".join([measured(), "", "```", K[key].rstrip("\n"), "```"])
    truth = testbed_truth()
    rows, within = [], []
    for part in ("comb", "eng"):
        for r in K[part]:
            key = r["name"]
            x, se = num(r, "fitted", key), num(r, "std_error", key)
            start = num(r, "initial", key)
            t = truth.get(key, start)  # a constant the test bed did not change
            z = (x - t) / se if se > 0 else float("inf")
            within.append((key, abs(z) <= 2))
            rows.append(["`%s`" % key, sig(start, 4), sig(t, 4),
                         "%s ± %s" % (sig(x, 4), sig(se, 2)), "%+.1f" % z])
    after = K["after"].splitlines()[0]
    before = K["before"].splitlines()[0]
    cb, ca = chi2_dof(before, "compare (engine file)"), chi2_dof(after, "compare (calibrated)")

    def strongest(corr):
        best = (0.0, "", "")
        for r in corr:
            for k, v in r.items():
                if k != "name" and k != r["name"] and abs(float(v)) > abs(best[0]):
                    best = (float(v), r["name"], k)
        return best

    kc, ke = strongest(K["comb_corr"]), strongest(K["eng_corr"])
    B["calibrate_after"] = "\n".join([
        measured(), "",
        "`tdsim compare out/calibrate_engine/calibrate/calibrated.ini`: χ²/dof %s over every "
        "measurement (the engine file: %s):" % (f(ca), f(cb)), "",
        "```", after, "```", "",
        "The constants against the test bed's (`scripts/gen_testbed.py`; a constant it did not "
        "change is the engine file's), with the standard errors of the fits and the distance "
        "in standard errors:", "",
        table(["key", "engine file (start)", "test bed", "fitted ± s.e.", "(fitted − test bed) / "
               "s.e."], rows), "",
        "The strongest correlations: %s and %s %s (traces), %s and %s %s (points)."
        % ("`%s`" % kc[1], "`%s`" % kc[2], f(kc[0], 3), "`%s`" % ke[1], "`%s`" % ke[2],
           f(ke[0], 3))])
    F["cal_chi_before"] = f(cb, 1)
    F["cal_chi_truth"] = f(chi2_dof(K["truth"].splitlines()[0], "compare (test bed's constants)"), 2)
    m = re.search(r"\((\d+) flat directions", K["eng_out"])
    if not m:
        raise Missing("calibrate engine: no '(N flat directions' in its output")
    F["cal_friction_flat"] = {"1": "one", "2": "two", "3": "three", "4": "four", "5": "five"}.get(
        m.group(1), m.group(1))
    F["cal_chi_after"] = f(ca, 2)
    F["cal_kact_r"] = f(kc[0], 3)
    worst_friction = max(abs((num(r, "fitted", r["name"]) - truth.get(r["name"], num(
        r, "initial", r["name"]))) / num(r, "std_error", r["name"])) for r in K["eng"])
    F["cal_friction_worst_z"] = f(worst_friction, 1)
    C.append(("calibration: the strongest correlation of the traces' fit is K2 with the "
              "activation temperature", {kc[1], kc[2]} == {"combustion.k2", "combustion.act_K"}))
    C.append(("calibration: every friction constant lies within one standard error of the test "
              "bed's", worst_friction <= 1))
    # what the text says about these figures
    C.append(("calibration: the traces' fit leaves chi2/dof below 1",
              chi2_dof(K["comb_out"], "calibrate combustion") < 1))
    C.append(("calibration: the shipped engine's friction fit used no friction shortcut",
              re.search(r"by the friction shortcut 0 ", K["eng_out"]) is not None))
    C.append(("calibration: the calibrated engine's chi2/dof is below the engine file's", ca < cb))
    C.append(("calibration: some constant departs from the test bed's by more than 2 standard "
              "errors (the text says the errors measure noise only)",
              not all(ok for _, ok in within)))
    return B, F


# ------------------------------------------------------------------------------ diagnosis

DIAG_SET = "crevice"  # the README's walk


def diagnosis_runs():
    """The walk of "Add it and watch the error fall" on one hidden set, and every hidden set
    diagnosed (the confusion table)."""
    base = os.path.join(OUT, "diagnose")
    os.makedirs(base, exist_ok=True)
    case = "data/testbed/hidden/%s/case.ini" % DIAG_SET
    R = {}
    R["compare"], _, _, _ = tdsim(["compare", case, "--out", os.path.join(base, "compare"),
                                   "-j", "2", "--no-plots", "--quiet"], "diagnose_compare")
    R["excluded"], _, R["excluded_wall"], _ = tdsim(
        ["diagnose", case, "--refit", "--exclude", DIAG_SET, "-j", "2", "--no-plots", "--quiet",
         "--out", os.path.join(base, "excluded")], "diagnose_excluded",
        [os.path.join(base, "excluded", "diagnosis.csv")])
    d = os.path.join(base, "first")
    R["first"], _, R["first_wall"], _ = tdsim(
        ["diagnose", case, "--refit", "-j", "2", "--no-plots", "--quiet", "--out", d],
        "diagnose_first", [os.path.join(d, "diagnosis.csv")])
    R["after"], _, _, _ = tdsim(["compare", os.path.join(d, "with_%s.ini" % DIAG_SET), "--out",
                                 os.path.join(base, "after"), "-j", "2", "--no-plots", "--quiet"],
                                "diagnose_after")
    R["first_csv"] = read_csv(os.path.join(d, "diagnosis.csv"))
    sets = []
    for m in read_csv("data/testbed/hidden/MANIFEST.csv"):
        o = os.path.join(base, "set_" + m["set"])
        out, _, wall, _ = tdsim(["diagnose", "data/testbed/hidden/%s/case.ini" % m["set"],
                                 "--refit", "-j", "2", "--no-plots", "--quiet", "--out", o],
                                "diagnose_set_" + m["set"], [os.path.join(o, "diagnosis.csv")])
        sets.append((m, out, wall, read_csv(os.path.join(o, "diagnosis.csv"))))
    R["sets"] = sets
    # the issue's three-trace set of the six-cylinder engine: the shipped test bed's traces
    o = os.path.join(base, "traces6")
    R["traces6"], _, R["traces6_wall"], _ = tdsim(
        ["diagnose", "cases/calibrate_combustion.ini", "--measurements",
         "motored full_1500 part_1250 low_1000", "--refit", "-j", "2", "--no-plots", "--quiet",
         "--out", o], "diagnose_traces6", [os.path.join(o, "diagnosis.csv")])
    return R


def diagnosis_blocks(R, C, measured):
    """The blocks and inline figures of "Add it and watch the error fall", and its claims."""
    B, F = {}, {}
    for name in ("compare", "excluded", "first", "after"):
        B["diagnose_" + name] = "\n".join([measured(), "", "```", R[name].rstrip("\n"), "```"])
    cb = chi2_dof(R["compare"], "compare (hidden set)")
    ca = chi2_dof(R["after"], "compare (with the effect)")
    F["dg_chi_before"] = f(cb, 1)
    F["dg_chi_after"] = f(ca, 3)
    F["dg_wall"] = f(R["first_wall"], 0)
    ex = R["excluded"]
    C.append(("diagnosis: with the crevice excluded nothing is significant",
              "no candidate explains the error" in ex))
    C.append(("diagnosis: the signature says the closed part of the cycle",
              "closed part of the cycle" in ex))
    C.append(("diagnosis: the crevice ranks first and significant",
              R["first_csv"][0]["candidate"] == DIAG_SET and
              R["first_csv"][0]["verdict"] == "significant"))
    C.append(("diagnosis: with the crevice chi2/dof falls into [0.7, 1.5]", 0.7 <= ca <= 1.5))
    rows, ok, n, walls, partial, ntied, missed = [], 0, 0, [], set(), 0, []
    for m, out, wall, rs in R["sets"]:
        top = rs[0]
        sig_ = top["verdict"] == "significant"
        first = top["candidate"] if sig_ else "none significant"
        # two the data cannot tell apart: both named, and the set counts when its hidden one is
        # among them (the verdict says so, and which measurement would separate them)
        tied = sig_ and "not distinguishable with this data" in out and len(rs) > 1
        if tied:
            first = "%s or %s (not distinguishable)" % (top["candidate"], rs[1]["candidate"])
        base = re.search(r"chi2/dof ([\d.e+-]+)\n", out)
        mres = int(re.search(r"against (\d+) values", out).group(1))
        nbase = int(re.search(r"base refitted \((\d+) param", out).group(1))
        dof_after = f(float(top["chi2_after"]) / (mres - nbase - len(top["params"].split())), 3) \
            if sig_ else "–"
        if m["candidate"]:
            n += 1
            hit = first == m["candidate"] or (tied and m["candidate"] in (
                top["candidate"], rs[1]["candidate"]))
            ok += hit
            ntied += tied
            if not hit:
                missed.append(m["set"])
        walls.append(wall)
        if sig_ and not tied and len(rs) > 1 and rs[1]["verdict"] == "significant":
            partial.add("%s / %s" % (top["candidate"], rs[1]["candidate"]))
        second = "%s (%s)" % (rs[1]["candidate"], rs[1]["verdict"]) if len(rs) > 1 else ""
        rows.append(["`%s`" % m["set"], m["kind"], m["candidate"] or "nothing", first,
                     f(float(base.group(1)), 3) if base else "?", dof_after, second,
                     "%.0f s" % wall])
    B["diagnose_sets"] = "\n".join([
        measured(), "",
        table(["set", "data", "hidden", "ranked first (significant)", "χ²/dof base",
               "χ²/dof with it", "second", "time"], rows), "",
        "The hidden one ranked first, or among two the verdict calls not distinguishable (%d "
        "such set%s), on %d of %d sets; the sets without gave no significant candidate; %s." % (
            ntied, "" if ntied == 1 else "s", ok, n, "no other two significant candidates" if not partial else
            "significant together but told apart by Delta AIC: " + ", ".join(sorted(partial)))])
    F["dg_first"] = "%d of %d" % (ok, n)
    F["dg_time_max"] = f(max(walls), 0)
    F["dg_time_max_traces"] = f(max(w for (m, _, w, _) in R["sets"] if m["kind"] == "traces"), 0)
    F["dg_points6_max"] = f(max(w for (m, _, w, _) in R["sets"] if m["kind"] == "points"), 0)
    F["dg_cycles6_max"] = f(max(w for (m, _, w, _) in R["sets"] if m["kind"] == "cycles"), 0)
    F["dg_traces6_time"] = f(R["traces6_wall"], 0)
    F["dg_traces6_cands"] = re.search(r"diagnosed: (\d+) candidates", R["traces6"]).group(1)
    F["dg_traces6_first"] = re.search(r"^verdict: (.*)$", R["traces6"], re.M).group(1)
    C.append(("diagnosis: the hidden effect ranks first on at least 9 in 10 of the sets",
              10 * ok >= 9 * n))
    C.append(("diagnosis: a set missed can only be the small boost leak of a single step "
              "(boost_leak6_small_step), its twin with two steps not (missed: %s)"
              % (", ".join(missed) or "none"), set(missed) <= {"boost_leak6_small_step"}))
    small = [out for m, out, _, _ in R["sets"] if m["set"] == "boost_leak6_small_step"]
    small_rs = [rs for m, _, _, rs in R["sets"] if m["set"] == "boost_leak6_small_step"]
    vs = re.search(r"^verdict: boost_leak: significant \(p = ([\d.e+-]+), level [\d.]+, "
                   r"Bonferroni over (\d+) candidates\)", small[0], re.M) if small else None
    tie = re.search(r"^verdict: boost_leak and (\S+) are both significant \(level [\d.]+, "
                    r"Bonferroni over (\d+) candidates\) and not distinguishable", small[0],
                    re.M) if small else None
    if missed:
        F["dg_small_leak"] = ("the one missed is the small boost leak of a single load step, "
                              "which over all the candidates is not significant")
    elif tie:
        pv = {row["candidate"]: float(row["p_value"]) for row in small_rs[0] if row["p_value"]}
        other = tie.group(1)
        sep = re.search(r"^to separate them: the case at (\S+) rpm separates \S+ from \S+ by "
                        r"([\d.]+) sigma", small[0], re.M)
        F["dg_small_leak"] = (
            "the least clear is the small boost leak of a single load step, significant at "
            "p = %s after Bonferroni's correction over %s candidates but together with `%s` "
            "(p = %s), which this data does not tell apart from it%s"
            % (sig(pv["boost_leak"], 3), tie.group(2), other, sig(pv[other], 2),
               " (the verdict names a run at %s rpm that would separate them by %s σ)"
               % sep.groups() if sep else ""))
    elif vs:
        F["dg_small_leak"] = ("the least clear is the small boost leak of a single load step, "
                              "significant at p = %s after Bonferroni's correction over %s "
                              "candidates, with `%s` (%s) behind it"
                              % (vs.groups() + (small_rs[0][1]["candidate"],
                                                small_rs[0][1]["verdict"])))
    else:
        raise Missing("diagnosis: boost_leak6_small_step neither missed nor significant")
    C.append(("diagnosis: the sets without anything hidden give no significant candidate",
              all(rs[0]["verdict"] != "significant" for m, _, _, rs in R["sets"]
                  if not m["candidate"])))
    return B, F


# ------------------------------------------------------------------------------ the README

# (names are lower case: the README's prose can show the markers with NAME)
BLOCK = re.compile(r"(<!-- figures:([a-z0-9_]+) begin \(make readme-figures\) -->\n)(.*?)"
                   r"(<!-- figures:\2 end -->)", re.S)
INLINE = re.compile(r"(<!--f:([a-z0-9_]+)-->)(.*?)(<!--/f-->)")


def wrap(md, width=100):
    """Prose lines of a block wrapped at width (tables and code as they are)."""
    out, code = [], False
    for line in md.split("\n"):
        if line.startswith("```"):
            code = not code
        if code or line.startswith("|") or line.startswith("```") or len(line) <= width:
            out.append(line)
        else:
            out.append(textwrap.fill(line, width, break_long_words=False,
                                     break_on_hyphens=False))
    return "\n".join(out)


def rewrite(texts, blocks, inline):
    """The files' texts with every marked block and inline figure replaced."""
    seen_b, seen_f = set(), set()

    def sub_block(m):
        name = m.group(2)
        if name not in blocks:
            raise Missing("README.md: block %s has no figures" % name)
        seen_b.add(name)
        return m.group(1) + wrap(blocks[name]).rstrip("\n") + "\n" + m.group(4)

    def sub_inline(m):
        name = m.group(2)
        if name not in inline:
            raise Missing("README.md: inline figure %s has no value" % name)
        seen_f.add(name)
        return m.group(1) + inline[name] + m.group(4)

    out = {}
    for path, text in texts.items():
        names = [m.group(2) for m in BLOCK.finditer(text)]
        if len(set(names)) != len(names):
            raise Missing("%s: a figures block appears twice" % path)
        text = BLOCK.sub(sub_block, text)
        text = INLINE.sub(sub_inline, text)
        opened = len(re.findall(r"<!-- figures:[a-z0-9_]+ begin", text))
        if opened != len(names):
            raise Missing("%s: a figures block is not closed by its end marker" % path)
        if len(re.findall(r"<!--f:[a-z0-9_]", text)) != len(INLINE.findall(text)):
            raise Missing("%s: an inline figure is not closed by <!--/f-->" % path)
        out[path] = text
    missing = (set(blocks) - seen_b) | (set(inline) - seen_f)
    if missing:
        raise Missing("figures without a place in %s: %s" % (" or ".join(texts),
                                                           ", ".join(sorted(missing))))
    return out


def only_part(what, runs, blocks_of):
    """--only=WHAT: that walk's blocks alone (runs() makes its runs, blocks_of(R, C, measured)
    its blocks and inline figures), the rest of the README untouched."""
    os.makedirs(OUT, exist_ok=True)
    cpu, cores = machine()
    load = load_average()
    date = datetime.date.today().isoformat()
    rev = commit()
    measured = lambda extra="": ("*Run by `make readme-figures` on %s, %d cores, %s (tdsim %s; "
                                 "load average %.1f)%s.*" % (cpu, cores, date, rev, load, extra))
    C = []
    blocks, inline = blocks_of(runs(), C, measured)
    false = [c for c, ok in C if not ok]
    if false:
        raise Missing("statements of the README's text are no longer true; revise the text:\n  "
                      + "\n  ".join(false))
    with open(README) as fh:
        text = fh.read()

    def sub(m):
        return m.group(1) + wrap(blocks[m.group(2)]).rstrip("\n") + "\n" + m.group(4) \
            if m.group(2) in blocks else m.group(0)
    new = BLOCK.sub(sub, text)
    new = INLINE.sub(lambda m: m.group(1) + inline[m.group(2)] + m.group(4)
                     if m.group(2) in inline else m.group(0), new)
    if new != text:
        with open(README + ".tmp", "w") as fh:
            fh.write(new)
        os.replace(README + ".tmp", README)
    print("readme_figures: %s: %d %s blocks, %d inline figures" % (README, len(blocks), what,
                                                                 len(inline)))


def main():
    os.chdir(ROOT)
    if not os.access(TDSIM, os.X_OK) or not os.path.exists("build/libtdsim.a"):
        die("build/tdsim and build/libtdsim.a are needed: run `make readme-figures`")
    parts = {"calibration": (calibration_runs, calibration_blocks),
             "diagnosis": (diagnosis_runs, diagnosis_blocks)}
    if ONLY:
        if len(ONLY) != 1 or ONLY[0] not in parts:
            die("--only: only --only=calibration and --only=diagnosis are known")
        try:
            only_part(ONLY[0], *parts[ONLY[0]])
        except Missing as e:
            die(str(e))
        return
    try:
        R = run_all()
        eng, cyl, summ = columns_of_record_c()
        check_columns(eng, cyl, summ, R)
        blocks, inline, claims = figures(R, eng, cyl, summ)
        reg = registry()
        texts = {}
        for path in FILES:
            with open(path) as fh:
                texts[path] = fh.read()
        check_keys(reg, texts, claims)
        check_defaults(reg, claims)
        false = [c for c, ok in claims if not ok]
        if false:
            raise Missing("statements of the README's text are no longer true; revise the text:\n  "
                          + "\n  ".join(false))
        news = rewrite(texts, blocks, inline)
    except Missing as e:
        die(str(e))
    for path in FILES:
        if news[path] != texts[path]:
            tmp = path + ".tmp"
            with open(tmp, "w") as fh:
                fh.write(news[path])
            os.replace(tmp, path)
            print("readme_figures: %s rewritten" % path)
        else:
            print("readme_figures: %s unchanged" % path)
    print("readme_figures: %d blocks, %d inline figures" % (len(blocks), len(inline)))


if __name__ == "__main__":
    main()
