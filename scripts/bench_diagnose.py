#!/usr/bin/env python3
"""tdsim diagnose on the shipped hidden-effect sets and test-bed data (make bench-diagnose).

For every set of data/testbed/hidden/MANIFEST.csv: tdsim diagnose --refit -j 2 over all
candidates; what ranks first against what is hidden (the confusion table), chi^2/dof of the base
and of the first candidate's fit, the verdict, the wall time; then tdsim compare of
with_<first>.ini (chi^2/dof after switching it on); and, for each set whose hidden effect ranked
first, diagnose again with it excluded (--exclude): the verdict must not call another candidate
significant.  Then the speed targets of the issue: all candidates of the three-trace set of the
shipped test bed (cases/calibrate_combustion.ini --measurements: three fired traces and a motored
one of the six-cylinder engine's cylinder 1, its four combustion constants refitted) and of its
points set (cases/calibrate_friction.ini --measurements: the full- and part-load points, its six
friction constants refitted).
Not a test: nothing fails on time.  Only the standard library; tdsim must be built.

    python3 scripts/bench_diagnose.py [--tdsim build/tdsim] [--sets a,b] [--no-testbed]
"""
import argparse
import csv
import os
import re
import shutil
import subprocess
import sys
import time

W = "build/bench_diagnose"


def run(args):
    t0 = time.time()
    p = subprocess.run(args, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit("bench_diagnose: %s failed (%d):\n%s%s" % (" ".join(args), p.returncode,
                                                             p.stdout, p.stderr))
    return p.stdout, time.time() - t0


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def chi2dof(out):
    m = re.search(r"chi2 ([0-9.e+-]+) over ([0-9]+) values with a sigma, chi2/dof ([0-9.e+-]+)",
                  out)
    return float(m.group(3)) if m else float("nan")


def diagnose(t, case, out, extra=()):
    stdout, secs = run([t, "diagnose", case, "--refit", "-j", "2", "--no-plots", "--quiet",
                        "--out", out] + list(extra))
    r = rows(os.path.join(out, "diagnosis.csv"))
    verdict = re.search(r"^verdict: (.*)$", stdout, re.M).group(1)
    base = re.search(r"chi2/dof ([0-9.e+-]+)\n", stdout)
    return r, verdict, float(base.group(1)) if base else float("nan"), secs, stdout


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tdsim", default="build/tdsim")
    ap.add_argument("--sets", default=None)
    ap.add_argument("--no-testbed", action="store_true")
    a = ap.parse_args()
    t = a.tdsim
    shutil.rmtree(W, ignore_errors=True)
    os.makedirs(W)
    cpu = ""
    for line in open("/proc/cpuinfo"):
        if line.startswith("model name"):
            cpu = line.split(":", 1)[1].strip()
            break
    print("tdsim diagnose benchmarks: %d cores (%s), -j 2" % (os.cpu_count(), cpu))
    man = rows("data/testbed/hidden/MANIFEST.csv")
    if a.sets:
        man = [m for m in man if m["set"] in a.sets.split(",")]
    print("\n%-22s %-22s %-7s %-28s %9s %9s %9s %7s  %s" % (
        "set", "hidden", "kind", "ranked first", "chi2/dof", "fitted", "compare", "time",
        "verdict"))
    first_ok = n_hidden = 0
    excl = []
    for m in man:
        s, hidden = m["set"], m["hidden"]
        case = "data/testbed/hidden/%s/case.ini" % s
        out = os.path.join(W, s)
        r, verdict, base, secs, _ = diagnose(t, case, out)
        top = r[0]
        fitted = float(top["chi2_after"]) if top["chi2_after"] else float("nan")
        dof = float("nan")
        sig = top["verdict"] == "significant"
        first = top["candidate"] if sig else "(none significant)"
        comp = float("nan")
        ini = os.path.join(out, "with_%s.ini" % top["candidate"])
        if sig and os.path.exists(ini):
            cout, _ = run([t, "compare", ini, "-j", "2", "--no-plots", "--out", out + "_cmp"])
            comp = chi2dof(cout)
        if hidden != "none":
            n_hidden += 1
            want = m.get("candidate") or hidden   # the name diagnose gives it
            first_ok += first == want
            if first == want:
                excl.append((s, want))
        print("%-22s %-22s %-7s %-28s %9.4g %9.6g %9.4g %6.1fs  %s" % (
            s, hidden, m["kind"], first, base, fitted, comp, secs, verdict[:90]))
    print("\nhidden effect ranked first (and significant): %d of %d" % (first_ok, n_hidden))
    print("\nwith the hidden effect excluded:")
    for s, want in excl[:4]:
        out = os.path.join(W, s + "_excluded")
        r, verdict, base, secs, so = diagnose(t, "data/testbed/hidden/%s/case.ini" % s, out,
                                              ["--exclude", want])
        sigs = [x["candidate"] for x in r if x["verdict"] == "significant"]
        sigt = re.search(r"^residual signature: (.*)$", so, re.M)
        print("  %s without %s (%.1f s): significant: %s; verdict: %s" % (
            s, want, secs, ", ".join(sigs) or "none", verdict))
        if sigt:
            print("    signature: %s" % sigt.group(1))
    if a.no_testbed:
        return
    print("\nspeed (all candidates, --refit, -j 2):")
    for name, meas, what, target in (
            ("calibrate_combustion", "motored full_1500 part_1250 low_1000",
             "three fired traces and a motored one", 120),
            ("calibrate_friction", "full_load part_load", "the full- and part-load points", 300)):
        out = os.path.join(W, name)
        r, verdict, base, secs, so = diagnose(t, "cases/%s.ini" % name, out,
                                              ["--measurements", meas])
        n = re.search(r"diagnosed: ([0-9]+) candidates", so).group(1)
        tm = re.search(r"^time: (.*)$", so, re.M).group(1)
        print("  %s --measurements '%s' (%s): %s candidates, %.1f s wall (target %d s); %s" % (
            name, meas, what, n, secs, target, tm))
        print("    first: %s (%s); verdict: %s" % (r[0]["candidate"], r[0]["verdict"], verdict))

if __name__ == "__main__":
    main()
