#!/usr/bin/env python3
"""Make the test-bed data of data/testbed/ with tdsim itself.

The "engine on the test bed" is tdsim's model of the MWM TbRHS 518S (cases/load_step_10_75.ini)
with TRUE constants that differ from the engine file's: the comparison (tdsim compare
cases/compare_testbed.ini) then shows what a user sees when the model's constants are a little
off, and a calibration can try to recover them.  What the test bed records is written the way
test beds and indicating systems write it: raw text tables with headers or without, tabs,
blanks or commas, gauge kPa, an angle scale with its own origin, a TDC offset of the encoder, a
pressure offset of the piezo transducer that drifts from cycle to cycle, cycle-to-cycle
variation of the combustion, and sensor noise of a stated standard deviation on every channel
(NOISE below).

    python3 scripts/gen_testbed.py [--out data/testbed] [--seed 518] [--jobs 2]
                                   [--effect none|constant|EFFECT] [--tdsim build/tdsim]
    python3 scripts/gen_testbed.py --hidden SET|all [--seed N] [--out DIR]

--effect adds a hidden effect to the engine on the test bed (one the model does not know):
"constant" is a wrong constant of the engine, any other name an effect of tdsim's library
(tdsim effects) at a typical magnitude (EFFECTS below).  New effects are one entry of EFFECTS:
the model keys that switch the effect on in the engine on the test bed.

--hidden writes the hidden-effect sets of data/testbed/hidden/ (for tdsim diagnose): each set
is a small test bed of its own, its engine with one hidden effect (or one wrong constant, or
nothing) of a magnitude drawn by the set's seed from the range of HIDDEN below, nuisance
deviations of the constants its case calibrates (NUISANCE) and sensor noise, with its case,
its README and a line in MANIFEST.csv (set, hidden, kind, candidate: what a user knows of it).
The single-cylinder sets (HIDDEN_SETS, kind traces) record a DI cylinder's pressure motored
and fired; the six-cylinder sets (HIDDEN6_SETS) the MWM engine of BASE on the test bed: a
small map of steady points (kind points) or the 10 -> 75 % load step cycle by cycle (kind
cycles).  --hidden SET rewrites that set and its MANIFEST line only (the others' lines are
kept as they are).
Only the Python standard library is used; tdsim must be built (make).
"""
import argparse
import concurrent.futures
import csv
import math
import os
import random
import shutil
import subprocess
import sys
import tempfile
import textwrap

BASE = "cases/load_step_10_75.ini"

# The engine on the test bed: these constants differ from data/engines/mwm_tbrhs518s.ini.
TRUE = [
    "friction.c1=27.5",            # engine file 25
    "friction.c2=0.185",           # 0.197
    "friction.c5=2.30",            # 2.149
    "combustion.k1=0.0088",        # 0.008
    "combustion.k2=850000",        # 1e6
    "heat_transfer.annand_a_main=0.46",  # 0.4
]

# Hidden effects: model keys that change the engine on the test bed, unknown to the model.
EFFECTS = {
    "none": [],
    "constant": ["cylinder.compression_ratio=17.2"],  # a wrong constant: 17.7 in the file
    "blowby": ["effects.blowby=on", "blowby.area_mm2=0.5"],
    "crevice": ["effects.crevice=on", "crevice.volume_cm3=2.5"],
    "intake_heating": ["effects.intake_heating=on", "intake_heating.temperature_rise_K=20"],
    "boost_leak": ["effects.boost_leak=on", "boost_leak.area_mm2=20"],
    "injector_fault": ["effects.injector_fault=on", "injector_fault.cylinder=3",
                       "injector_fault.fuel_factor=0.9"],
    "ignition_delay": ["effects.ignition_delay=on", "ignition_delay.delay_factor=1"],
    "combustion_turbulence": ["effects.combustion_turbulence=on",
                              "combustion_turbulence.woschni_c2_m_sK=0.00324"],
    "fumigated_fuel": ["effects.fumigated_fuel=on", "fumigated_fuel.mass_flow_kg_h=5"],
}

# The hidden-effect sets (--hidden): name, what is hidden, the set's seed.  A model effect's
# magnitude is drawn uniformly from HIDDEN's range (a test bed's: the effect library's typical
# values, tdsim effects); "tdc_offset" and "pressure_offset" are the indicating system's (the
# file's angles and pressures), "constant" a wrong constant, "none" nothing.
HIDDEN_SETS = [
    ("none_a", "none", 1201), ("none_b", "none", 1202),
    ("blowby", "blowby", 1203), ("crevice", "crevice", 1204),
    ("intake_heating", "intake_heating", 1205), ("injector_fault", "injector_fault", 1206),
    ("ignition_delay", "ignition_delay", 1207),
    ("combustion_turbulence", "combustion_turbulence", 1208),
    ("fumigated_fuel", "fumigated_fuel", 1209), ("tdc_offset", "tdc_offset", 1210),
    ("pressure_offset", "pressure_offset", 1211), ("constant", "constant", 1212),
]
HIDDEN = {  # what: (keys switching it on, the key drawn, its range)
    "blowby": (["effects.blowby=on"], "blowby.area_mm2", 0.4, 1.0),
    "crevice": (["effects.crevice=on"], "crevice.volume_cm3", 2.0, 4.0),
    "intake_heating": (["effects.intake_heating=on"], "intake_heating.temperature_rise_K",
                       12.0, 30.0),
    "injector_fault": (["effects.injector_fault=on", "injector_fault.cylinder=1"],
                       "injector_fault.fuel_factor", 0.86, 0.94),
    "ignition_delay": (["effects.ignition_delay=on"], "ignition_delay.delay_factor", 2.5, 3.5),
    "combustion_turbulence": (["effects.combustion_turbulence=on"],
                              "combustion_turbulence.woschni_c2_m_sK", 0.0025, 0.004),
    "fumigated_fuel": (["effects.fumigated_fuel=on"], "fumigated_fuel.mass_flow_kg_h", 0.4, 0.9),
    "tdc_offset": ([], "tdc_offset.shift_deg", 0.2, 0.8),
    "pressure_offset": ([], "pressure_offset.offset_bar", 0.15, 0.4),
    "constant": ([], "combustion.act_K", 8300.0, 8800.0),   # the case's 7800
}
HIDDEN_BASE = "cases/single_cylinder_di.ini"
HIDDEN_CASE = {"combustion.k1": 0.010, "heat_transfer.annand_a_main": 0.40}  # as the case says
NUISANCE = 0.04            # relative sigma of the true values of the calibrated constants
HIDDEN_SIGMA_BAR = 0.05    # white noise of every sample
HIDDEN_SOLVER = ["solver.scheme=fixed"]  # a smooth map of the parameters (no step control)
HIDDEN_TRACES = [  # name, the model keys of the measurement's run, description
    ("motored", ["injection.mass_mg=0", "plenum.exhaust_temperature_K=700",
                 "plenum.exhaust_burned_fraction=0"], "motored at 1500 rpm"),
    ("fired", [], "fired, 210 mg per cycle at 1500 rpm"),
]

# Sensor noise, one standard deviation (in the column's unit), of what the test bed writes.
NOISE = {
    "speed_rpm": 1.0, "brake_torque_Nm": 3.0, "rack_mm": 0.03, "boost_bar": 0.008,
    "p_exh_bar": 0.01, "T_im_K": 1.5, "T_em_K": 5.0, "tc_rpm": 300.0,
    "air_flow_kg_s": "1%", "bsfc_g_kWh": "1%", "pmax_bar": 0.8, "imep_bar": 0.08,
}
TRACE_NOISE_BAR = 0.05     # indicating system: white noise on every sample
PIEZO_OFFSET_BAR = -0.35   # the transducer's offset (a piezo measures changes) ...
PIEZO_DRIFT_BAR = 0.04     # ... and its drift from cycle to cycle
ENCODER_TDC_DEG = 0.8      # the encoder's TDC mark is late: file angle = true angle + this
CCV_K1 = [0.80, 0.90, 1.00, 1.10, 1.20]  # combustion variants (x K1) the cycles are mixed from
CCV_SPREAD = 0.45          # standard deviation of a cycle's position among the variants

FULL_LOAD_SPEEDS = [1000, 1100, 1200, 1250, 1300, 1400, 1500]
PART_LOAD = [(1000, 25), (1000, 50), (1250, 25), (1250, 50), (1250, 75), (1500, 25), (1500, 50),
             (1500, 75)]      # speed rpm, load % of 1520 N m
TRACES = [  # name, speed, rack mm, cycles, file format
    ("full_1500", 1500, 12.0, 50, "tab_bar_origin360"),
    ("part_1250", 1250, 7.0, 50, "blank_kpa_gauge_closed"),
    ("low_1000", 1000, 4.5, 50, "comma_mpa_from_m180"),
]
MOTORED = ("motored_1250", 1250, 20)
MOTORED_SET = ["engine.airpath=plenum", "injection.mode=direct", "injection.mass_mg=0",
               "plenum.intake_pressure_bar=1.5", "plenum.intake_temperature_K=320",
               "plenum.exhaust_pressure_bar=1.4", "plenum.exhaust_temperature_K=600",
               "plenum.exhaust_burned_fraction=0"]
POINT_COLUMNS = ["boost_bar", "T_im_K", "T_em_K", "air_flow_kg_s", "bsfc_g_kWh"] + \
    ["pmax_bar_cyl%d" % k for k in range(1, 7)] + ["imep_bar_cyl%d" % k for k in range(1, 7)]
CYCLE_COLUMNS = ["speed_rpm", "rack_mm", "boost_bar", "p_exh_bar", "tc_rpm", "T_em_K",
                 "pmax_bar_cyl1"]


def noise_of(column):
    """The noise of a column: (absolute sigma, relative sigma)."""
    base = column.split("_cyl")[0]
    s = NOISE.get(base, NOISE.get(column))
    if isinstance(s, str):
        return 0.0, float(s.rstrip("%")) / 100
    return (s or 0.0), 0.0


def noisy(rng, column, v):
    a, r = noise_of(column)
    return v + rng.gauss(0, math.hypot(a, r * abs(v)))


class Tdsim:
    def __init__(self, exe, sets, work):
        self.exe, self.sets, self.work = exe, sets, work
        self.n = 0

    def run(self, command, options, tag, extra=()):
        """tdsim COMMAND BASE with the true constants, the effect and extra; its directory."""
        out = os.path.join(self.work, tag)
        args = [self.exe, command, BASE, "--out", out] + list(options)
        if command == "run":
            args += ["--no-plots", "--quiet"]
        for s in self.sets + list(extra):
            args += ["--set", s]
        p = subprocess.run(args, capture_output=True, text=True)
        if p.returncode != 0:
            sys.exit("gen_testbed: %s failed:\n%s%s" % (" ".join(args), p.stdout, p.stderr))
        return out


def read_rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def steady_point(t, speed, rack=None, load=None):
    extra = ["operating.speed_rpm=%g" % speed]
    if rack is not None:
        extra += ["crank.mode=fixed_speed", "operating.rack_mm=%g" % rack,
                  "turbo.speed_initial_rpm=60000"]
    else:
        extra += ["crank.mode=free", "load.initial_pct=%g" % load, "load.final_pct=%g" % load,
                  "load.ref_speed_rpm=%g" % speed]
    tag = "steady_%g_%s" % (speed, "r%g" % rack if rack is not None else "l%g" % load)
    out = t.run("steady", [], tag, extra)
    return read_rows(os.path.join(out, "steady.csv"))[0]


def trace_run(t, speed, rack, k1_factor, extra=()):
    """Cylinder 1's pressure (angle, bar) of one steady cycle on the dynamometer."""
    extra = ["crank.mode=fixed_speed", "operating.speed_rpm=%g" % speed, "run.cycles=1",
             "run.trace_step_deg=0.5"] + list(extra)
    if rack is not None:
        extra += ["operating.rack_mm=%g" % rack, "turbo.speed_initial_rpm=60000",
                  "combustion.k1=%.8g" % (k1_factor * true_value("combustion.k1", 0.008))]
    out = t.run("run", ["--traces"], "trace_%g_%s_%g" % (speed, rack, k1_factor), extra)
    rows = read_rows(os.path.join(out, "traces.csv"))
    return sorted((float(r["angle_deg"]), float(r["p_bar_cyl1"])) for r in rows)


TRUE_SETS = {}


def true_value(key, default):
    return float(TRUE_SETS.get(key, default))


def write_points(path, header, rows, sep):
    with open(path, "w") as f:
        f.write(sep.join(header) + "\n")
        for r in rows:
            f.write(sep.join(r) + "\n")


def gen_points(t, rng, out, jobs):
    with concurrent.futures.ThreadPoolExecutor(jobs) as ex:
        full = list(ex.map(lambda s: steady_point(t, s, rack=12), FULL_LOAD_SPEEDS))
        part = list(ex.map(lambda p: steady_point(t, p[0], load=p[1]), PART_LOAD))
    # full load: the dynamometer holds the speed, the rack is at its stop; blanks, a header,
    # the air flow with its own sigma column
    header = ["point", "speed_rpm", "rack_mm", "brake_torque_Nm"] + POINT_COLUMNS + \
        ["air_flow_kg_s_sigma"]
    rows = []
    for s, r in zip(FULL_LOAD_SPEEDS, full):
        vals = ["FL%d" % s, "%d" % s, "12"]
        vals.append("%.1f" % noisy(rng, "brake_torque_Nm", float(r["brake_torque_Nm"])))
        for c in POINT_COLUMNS:
            vals.append("%.5g" % noisy(rng, c, float(r[c])))
        vals.append("%.3g" % (0.01 * float(r["air_flow_kg_s"])))
        rows.append(vals)
    write_points(os.path.join(out, "full_load.txt"), header, rows, "  ")
    # part load: speed and torque set by the test bed (torque measured, with its noise); tabs
    header = ["point", "speed_rpm", "brake_torque_Nm"] + POINT_COLUMNS
    rows = []
    for (s, l), r in zip(PART_LOAD, part):
        vals = ["PL%d_%d" % (s, l), "%d" % s,
                "%.1f" % noisy(rng, "brake_torque_Nm", float(r["brake_torque_Nm"]))]
        for c in POINT_COLUMNS:
            vals.append("%.5g" % noisy(rng, c, float(r[c])))
        rows.append(vals)
    write_points(os.path.join(out, "part_load.txt"), header, rows, "\t")


def gen_cycles(t, rng, out):
    for final, name, sep in ((50, "load_step_10_50.csv", ","), (75, "load_step_10_75.txt", "\t")):
        d = t.run("run", [], "step_%d" % final, ["load.final_pct=%d" % final])
        rows = read_rows(os.path.join(d, "cycles.csv"))
        with open(os.path.join(out, name), "w") as f:
            if sep == "\t":
                f.write("# test bed log, one row per engine cycle (10 -> 75 % load in 1.3 s)\n")
            f.write(sep.join(["cycle", "t_s"] + CYCLE_COLUMNS) + "\n")
            for r in rows:
                vals = [r["cycle"], "%.5f" % float(r["t_s"])]
                vals += ["%.6g" % noisy(rng, c, float(r[c])) for c in CYCLE_COLUMNS]
                f.write(sep.join(vals) + "\n")


def interp(pts, a):
    """Linear interpolation of the periodic (angle, p) list at angle a (deg, -360..360)."""
    a = (a + 360) % 720 - 360
    lo, hi = 0, len(pts) - 1
    if a <= pts[0][0] or a >= pts[-1][0]:
        (a0, p0), (a1, p1) = pts[-1], pts[0]
        a1 += 720
        if a < a0:
            a += 720
        return p0 + (p1 - p0) * (a - a0) / (a1 - a0)
    while hi - lo > 1:
        m = (lo + hi) // 2
        if pts[m][0] <= a:
            lo = m
        else:
            hi = m
    (a0, p0), (a1, p1) = pts[lo], pts[hi]
    return p0 + (p1 - p0) * (a - a0) / (a1 - a0)


def cycles_of(rng, variants, ncycles):
    """Each cycle a mixture of two neighbouring combustion variants: a smooth variation."""
    mid = (len(variants) - 1) / 2
    out = []
    for _ in range(ncycles):
        u = min(max(mid + rng.gauss(0, CCV_SPREAD * mid), 0), len(variants) - 1 - 1e-9)
        i = int(u)
        w = u - i
        out.append(lambda a, i=i, w=w: (1 - w) * interp(variants[i], a) +
                   w * interp(variants[i + 1], a))
    return out


def write_trace(path, fmt, cycles, rng, amb=1.01325):
    """Write cycle functions p(true angle) as an indicating system exports them."""
    step = 0.5
    if fmt == "tab_bar_origin360":        # 0 .. 719.5, TDC at 360, bar absolute, tabs, header
        angles = [i * step for i in range(1440)]
        origin, conv, sep, header = 360.0, lambda p: "%.3f" % p, "\t", True
    elif fmt == "blank_kpa_gauge_closed":  # -360 .. 360 closed, kPa gauge, blanks, no header
        angles = [-360 + i * step for i in range(1441)]
        origin, conv, sep, header = 0.0, lambda p: "%.1f" % ((p - amb) * 100), " ", False
    elif fmt == "comma_mpa_from_m180":   # -180 .. 539.5, MPa absolute, commas, header
        angles = [-180 + i * step for i in range(1440)]
        origin, conv, sep, header = 0.0, lambda p: "%.5f" % (p / 10), ",", True
    else:                                 # the motored one: -360 .. 359.5, bar, blanks, header
        angles = [-360 + i * step for i in range(1440)]
        origin, conv, sep, header = 0.0, lambda p: "%.3f" % p, " ", True
    offsets = [PIEZO_OFFSET_BAR + rng.gauss(0, PIEZO_DRIFT_BAR) for _ in cycles]
    with open(path, "w") as f:
        if header:
            f.write(sep.join(["crank_angle_deg"] + ["cycle%d" % (i + 1)
                                                    for i in range(len(cycles))]) + "\n")
        for a in angles:
            true_a = a - origin - ENCODER_TDC_DEG
            cells = ["%.1f" % a]
            for c, off in zip(cycles, offsets):
                cells.append(conv(c(true_a) + off + rng.gauss(0, TRACE_NOISE_BAR)))
            f.write(sep.join(cells) + "\n")


def gen_traces(t, rng, out, jobs):
    with concurrent.futures.ThreadPoolExecutor(jobs) as ex:
        for name, speed, rack, n, fmt in TRACES:
            variants = list(ex.map(lambda f: trace_run(t, speed, rack, f), CCV_K1))
            write_trace(os.path.join(out, "trace_%s.%s" % (name, "csv" if "comma" in fmt
                                                          else "txt")),
                        fmt, cycles_of(rng, variants, n), rng)
    name, speed, n = MOTORED
    pts = trace_run(t, speed, None, 1.0, MOTORED_SET)
    write_trace(os.path.join(out, "trace_%s.txt" % name), "motored",
                [lambda a: interp(pts, a)] * n, rng)


def hidden_trace(exe, sets, work, tag):
    """One steady cycle of the single cylinder (angle deg, bar), the model's own grid."""
    out = os.path.join(work, tag)
    args = [exe, "run", HIDDEN_BASE, "--traces", "--no-plots", "--quiet", "--out", out]
    for x in sets:
        args += ["--set", x]
    p = subprocess.run(args, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit("gen_testbed: %s failed:\n%s%s" % (" ".join(args), p.stdout, p.stderr))
    rows = read_rows(os.path.join(out, "traces.csv"))
    last = rows[-1]["cycle"]
    return sorted({round(float(r["angle_deg"]), 9): float(r["p_bar"]) for r in rows
                   if r["cycle"] == last}.items())


HIDDEN_CASE_INI = """; A hidden-effect set for tdsim diagnose (data/testbed/hidden/README.md; this set's README.md).
; Made by scripts/gen_testbed.py --hidden {name}: do not edit.
include = {base}

[case]
name = hidden_{name}
description = single DI cylinder on a test bed with something the model may not know ({name})

[solver]
scheme = fixed

[combustion]
k1 = {k1}

[heat_transfer]
annand_a_main = {a}

[calibrate]
params = combustion.k1 heat_transfer.annand_a_main
bounds.combustion.k1 = 0.005 0.02
bounds.heat_transfer.annand_a_main = 0.25 0.6
maxeval = 120
{meas}"""

HIDDEN_MEAS = """
[measurement.{m}]
file = {m}.txt
kind = trace
description = {desc}
angle_column = 1
pressure_unit = bar
pressure_reference = absolute
angle_origin_deg = 0
pegging = none
tdc_shift_deg = 0
sigma.p_bar = {sigma}
{setline}"""

HIDDEN_README = """# Hidden-effect set `{name}`

**What is hidden:** {what}.

A test bed made by tdsim for `tdsim diagnose` (see `../README.md`): a single DI cylinder of the
MWM TbRHS 518S (`{base}`) at 1500 rpm on fixed plenums, its pressure recorded motored and
fired (`motored.txt`, `fired.txt`: the angle from -360 to 359.5 deg by 0.5 deg, firing TDC at
0, bar absolute, one mean cycle each) with white noise of sigma {sigma} bar on every sample.
The engine on the test bed differs from the case (`case.ini`) in:

* the hidden thing above, {mag};
* nuisance deviations of the two constants the case calibrates (`[calibrate] params`), each
  drawn with a relative sigma of {nuis:.0%}: combustion.k1 = {k1:.6g} (the case: {k1c}),
  heat_transfer.annand_a_main = {a:.6g} (the case: {ac}).

`tdsim diagnose data/testbed/hidden/{name}/case.ini --refit` fits those two first and with
every candidate.

How it was made (tdsim built; the random numbers from the seed):

    python3 scripts/gen_testbed.py --hidden {name} --seed {seed}
"""


def gen_hidden_set(a, name, what, seed, out, manifest):
    rng = random.Random(seed)
    k1 = HIDDEN_CASE["combustion.k1"] * math.exp(rng.gauss(0, NUISANCE))
    aa = HIDDEN_CASE["heat_transfer.annand_a_main"] * math.exp(rng.gauss(0, NUISANCE))
    true = HIDDEN_SOLVER + ["combustion.k1=%.8g" % k1, "heat_transfer.annand_a_main=%.8g" % aa]
    model_sets, shift, offset, mag = [], 0.0, 0.0, "nothing else"
    if what != "none":
        on, key, lo, hi = HIDDEN[what]
        v = rng.uniform(lo, hi)
        mag = "%s = %.4g (drawn from %g .. %g)" % (key, v, lo, hi)
        if what == "tdc_offset":
            shift = v
        elif what == "pressure_offset":
            offset = v
        else:
            model_sets = on + ["%s=%.8g" % (key, v)]
    os.makedirs(out, exist_ok=True)
    work = tempfile.mkdtemp(prefix="tdsim_hidden_")
    meas = ""
    try:
        for m, sets, desc in HIDDEN_TRACES:
            pts = hidden_trace(a.tdsim, true + model_sets + sets, work, m)
            with open(os.path.join(out, m + ".txt"), "w") as f:
                f.write("crank_angle_deg\tp_bar\n")
                for i in range(1440):
                    ang = -360 + 0.5 * i
                    p = interp(pts, ang - shift) + offset + rng.gauss(0, HIDDEN_SIGMA_BAR)
                    f.write("%.1f\t%.4f\n" % (ang, p))
            setline = "set = %s\n" % "; ".join(sets) if sets else ""
            meas += HIDDEN_MEAS.format(m=m, desc=desc, sigma=HIDDEN_SIGMA_BAR, setline=setline)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    with open(os.path.join(out, "case.ini"), "w") as f:
        # the engine's case from wherever the set is written (--out)
        base = os.path.relpath(os.path.abspath(HIDDEN_BASE), os.path.abspath(out))
        f.write(HIDDEN_CASE_INI.format(name=name, base=base,
                                       k1=HIDDEN_CASE["combustion.k1"],
                                       a=HIDDEN_CASE["heat_transfer.annand_a_main"], meas=meas))
    whats = {"none": "nothing: the engine is the model's, but for the nuisance deviations",
             "constant": "a wrong constant: the activation temperature combustion.act_K",
             "tdc_offset": "the indicating system's TDC offset (the file's angles late by it)",
             "pressure_offset": "a pressure offset of the transducer after its pegging"}
    with open(os.path.join(out, "README.md"), "w") as f:
        f.write(HIDDEN_README.format(
            name=name, what=whats.get(what, "the effect `%s` of tdsim's library" % what),
            base=HIDDEN_BASE, sigma=HIDDEN_SIGMA_BAR, mag=mag, nuis=NUISANCE, k1=k1,
            k1c=HIDDEN_CASE["combustion.k1"], a=aa, ac=HIDDEN_CASE["heat_transfer.annand_a_main"],
            seed=seed))
    # the candidate of tdsim diagnose that names it: the effect, the constant's key, or none
    cand = "" if what == "none" else HIDDEN[what][1] if what == "constant" else what
    manifest[name] = (what, "traces", cand)


# The six-cylinder hidden-effect sets: the MWM engine of BASE on the test bed, a small map of
# steady points (kind points) or the 10 -> 75 % load step cycle by cycle (kind cycles).  Name,
# what is hidden, kind, seed; the magnitude drawn from HIDDEN6's range as for HIDDEN.
HIDDEN6_SETS = [
    ("none6_a", "none", "points", 1301), ("none6_b", "none", "points", 1302),
    ("boost_leak6", "boost_leak", "points", 1303),
    ("intake_heating6", "intake_heating", "points", 1304),
    ("injector_fault6", "injector_fault", "points", 1305),
    ("combustion_turbulence6", "combustion_turbulence", "points", 1306),
    ("blowby6", "blowby", "points", 1307),
    ("constant6", "constant", "points", 1309),
    ("turbo_efficiency6", "turbo_efficiency", "points", 1308),
    ("none6_step", "none", "cycles", 1311),
    ("boost_leak6_step", "boost_leak", "cycles", 1312),
    # a smaller leak that one step cannot tell from a less efficient turbine, and the same
    # engine (the same seed) with the step diagnose's probe names, at 1.25 x the speed, too
    ("boost_leak6_small_step", "boost_leak_small", "cycles", 1313),
    ("boost_leak6_probe_step", "boost_leak_small", "cycles", 1313),
]
HIDDEN6_STEPS = {"boost_leak6_probe_step": [1475]}   # more steps: their initial speeds, rpm
HIDDEN6 = {  # what: (keys switching it on, the key drawn, its range, the diagnose candidate;
    #         a wrong constant's MANIFEST hidden is "constant")
    "boost_leak": (["effects.boost_leak=on"], "boost_leak.area_mm2", 12.0, 30.0, "boost_leak"),
    "intake_heating": (["effects.intake_heating=on"], "intake_heating.temperature_rise_K",
                       12.0, 30.0, "intake_heating"),
    # the paper's faulty pump element: cylinder 4 gets less fuel, at the pump's timing
    "injector_fault": (["effects.injector_fault=on", "injector_fault.cylinder=4",
                        "injector_fault.timing_shift_deg=0"],
                       "injector_fault.fuel_factor", 0.86, 0.94, "injector_fault_cyl4"),
    "combustion_turbulence": (["effects.combustion_turbulence=on"],
                              "combustion_turbulence.woschni_c2_m_sK", 0.0025, 0.004,
                              "combustion_turbulence"),
    "blowby": (["effects.blowby=on"], "blowby.area_mm2", 0.4, 1.0, "blowby"),
    "boost_leak_small": (["effects.boost_leak=on"], "boost_leak.area_mm2", 13.0, 15.0,
                         "boost_leak"),
    # a fouled aftercooler: its effectiveness's constant term (eq. 9c) lower than the case's
    "constant": ([], "aftercooler.b1", 0.45, 0.50, "aftercooler.b1"),
    # a turbine less efficient than its map: the points see the turbocharger's overall
    # efficiency only, which the compressor's and the shaft's constants change alike
    "turbo_efficiency": ([], "turbine.eff_scale", 0.88, 0.94, "turbine.eff_scale"),
}
# the constants the six-cylinder cases calibrate (as the engine file has them) and their bounds
HIDDEN6_CASE = {"friction.c1": (25.0, 10, 50), "combustion.k1": (0.008, 0.004, 0.016)}
HIDDEN6_FULL = [1000, 1250, 1500]               # rack at the stop (12 mm), the dynamometer
HIDDEN6_PART = [(1250, 50), (1500, 25), (1500, 75)]  # speed rpm, load %, the governor
HIDDEN6_CYCLES = 40        # of the load step: the ramp (0.2 .. 1.5 s) and the speed's minimum

HIDDEN6_CASE_INI = """; A hidden-effect set for tdsim diagnose (data/testbed/hidden/README.md; this set's README.md).
; Made by scripts/gen_testbed.py --hidden {name}: do not edit.
include = {base}

[case]
name = hidden_{name}
description = the six-cylinder engine on a test bed with something the model may not know ({name})
{run}
[friction]
c1 = {c1}

[combustion]
k1 = {k1}

[calibrate]
params = friction.c1 combustion.k1
bounds.friction.c1 = {c1lo} {c1hi}
bounds.combustion.k1 = {k1lo} {k1hi}
maxeval = 120
{meas}"""

HIDDEN6_POINTS_MEAS = """
[measurement.full_load]
file = full_load.txt
kind = points
description = full load, rack at the stop, {full} rpm
inputs = speed_rpm, rack_mm
sigma.brake_torque_Nm = 3
{sig}
[measurement.part_load]
file = part_load.txt
kind = points
description = part load under the governor: {part}
inputs = speed_rpm, brake_torque_Nm
sigma_rel.air_flow_kg_s = 0.01
{sig}"""

HIDDEN6_CYCLES_MEAS = """
[measurement.step]
file = step.txt
kind = cycles
description = load step 10 -> 75 % in 1.3 s at 1180 rpm, the first {n} cycles
sigma.speed_rpm = 1
sigma.rack_mm = 0.03
sigma.boost_bar = 0.008
sigma.p_exh_bar = 0.01
sigma.tc_rpm = 300
sigma.T_em_K = 5
sigma.pmax_bar_cyl1 = 0.8
"""

HIDDEN6_README = """# Hidden-effect set `{name}`

**What is hidden:** {what}.

{intro}

* the hidden thing above, {mag};
* nuisance deviations of the two constants the case calibrates (`[calibrate] params`), each
  drawn with a relative sigma of {nuis:.0%}: friction.c1 = {c1:.6g} (the case: {c1c:g}),
  combustion.k1 = {k1:.6g} (the case: {k1c:g}).  They are what a user calibrates first on such
  data: friction.c1, the rings' viscous-lubrication constant of the Rezeka-Henein friction
  (Rakopoulos et al., R5a), sets how much of the indicated work reaches the brake at every
  point (and with it the rack the governor needs) and is the least known of the engine's
  constants; combustion.k1, the Whitehouse-Way preparation constant (R1), sets how much of
  the fuel burns premixed, so the peak pressures, the efficiency and the exhaust temperature.
  Neither is an effect of the library, and a user fits them before asking what else is
  missing.

`tdsim diagnose data/testbed/hidden/{name}/case.ini --refit` fits those two first and with
every candidate.

How it was made (tdsim built; the random numbers from the seed):

    python3 scripts/gen_testbed.py --hidden {name} --seed {seed}
"""


def gen_hidden6_set(a, name, what, kind, seed, out, manifest):
    rng = random.Random(seed)
    c1 = HIDDEN6_CASE["friction.c1"][0] * math.exp(rng.gauss(0, NUISANCE))
    k1 = HIDDEN6_CASE["combustion.k1"][0] * math.exp(rng.gauss(0, NUISANCE))
    true = ["friction.c1=%.8g" % c1, "combustion.k1=%.8g" % k1]
    mag, cand = "nothing else", ""
    if what != "none":
        on, key, lo, hi, cand = HIDDEN6[what]
        v = rng.uniform(lo, hi)
        mag = "%s = %.4g (drawn from %g .. %g)" % (key, v, lo, hi)
        true += on + ["%s=%.8g" % (key, v)]
    os.makedirs(out, exist_ok=True)
    work = tempfile.mkdtemp(prefix="tdsim_hidden6_")
    try:
        t = Tdsim(a.tdsim, true, work)
        if kind == "points":
            with concurrent.futures.ThreadPoolExecutor(a.jobs) as ex:
                full = list(ex.map(lambda s: steady_point(t, s, rack=12), HIDDEN6_FULL))
                part = list(ex.map(lambda p: steady_point(t, p[0], load=p[1]), HIDDEN6_PART))
            header = ["point", "speed_rpm", "rack_mm", "brake_torque_Nm"] + POINT_COLUMNS + \
                ["air_flow_kg_s_sigma"]
            rows = []
            for s, r in zip(HIDDEN6_FULL, full):
                vals = ["FL%d" % s, "%d" % s, "12",
                        "%.1f" % noisy(rng, "brake_torque_Nm", float(r["brake_torque_Nm"]))]
                vals += ["%.5g" % noisy(rng, c, float(r[c])) for c in POINT_COLUMNS]
                vals.append("%.3g" % (0.01 * float(r["air_flow_kg_s"])))
                rows.append(vals)
            write_points(os.path.join(out, "full_load.txt"), header, rows, "  ")
            header = ["point", "speed_rpm", "brake_torque_Nm"] + POINT_COLUMNS
            rows = []
            for (s, l), r in zip(HIDDEN6_PART, part):
                vals = ["PL%d_%d" % (s, l), "%d" % s,
                        "%.1f" % noisy(rng, "brake_torque_Nm", float(r["brake_torque_Nm"]))]
                vals += ["%.5g" % noisy(rng, c, float(r[c])) for c in POINT_COLUMNS]
                rows.append(vals)
            write_points(os.path.join(out, "part_load.txt"), header, rows, "\t")
            sig = "".join("sigma.%s = %g\n" % (c, noise_of(c)[0]) for c in POINT_COLUMNS
                          if c not in ("air_flow_kg_s", "bsfc_g_kWh")) + \
                "sigma_rel.bsfc_g_kWh = 0.01\n"
            meas = HIDDEN6_POINTS_MEAS.format(
                full=", ".join("%d" % s for s in HIDDEN6_FULL),
                part=", ".join("%d rpm %d %%" % p for p in HIDDEN6_PART), sig=sig)
            run = ""
            data = ("its steady points on the test bed: full load with the rack at its stop "
                    "(12 mm) on the dynamometer at %s rpm (`full_load.txt`: the same columns "
                    "as the shipped `data/testbed/full_load.txt`) and part load under the "
                    "governor at %s of 1520 N m (`part_load.txt`, as "
                    "`data/testbed/part_load.txt`): brake torque, boost, T_im, T_em, air "
                    "flow, bsfc, pmax and imep of every cylinder." % (
                        ", ".join("%d" % s for s in HIDDEN6_FULL),
                        ", ".join("%d rpm %d %%" % p for p in HIDDEN6_PART)))
        else:
            d = t.run("run", [], "step", ["run.cycles=%d" % HIDDEN6_CYCLES])
            rows = read_rows(os.path.join(d, "cycles.csv"))
            with open(os.path.join(out, "step.txt"), "w") as f:
                f.write("# test bed log, one row per engine cycle (10 -> 75 % load in 1.3 s)\n")
                f.write("\t".join(["cycle", "t_s"] + CYCLE_COLUMNS) + "\n")
                for r in rows:
                    vals = [r["cycle"], "%.5f" % float(r["t_s"])]
                    vals += ["%.6g" % noisy(rng, c, float(r[c])) for c in CYCLE_COLUMNS]
                    f.write("\t".join(vals) + "\n")
            meas = HIDDEN6_CYCLES_MEAS.format(n=HIDDEN6_CYCLES)
            for speed in HIDDEN6_STEPS.get(name, []):
                d = t.run("run", [], "step_%d" % speed, ["run.cycles=%d" % HIDDEN6_CYCLES,
                                                         "operating.speed_rpm=%d" % speed])
                rows = read_rows(os.path.join(d, "cycles.csv"))
                with open(os.path.join(out, "step_%d.txt" % speed), "w") as f:
                    f.write("# test bed log, one row per engine cycle (10 -> 75 %% load in 1.3 s "
                            "from %d rpm)\n" % speed)
                    f.write("\t".join(["cycle", "t_s"] + CYCLE_COLUMNS) + "\n")
                    for r in rows:
                        vals = [r["cycle"], "%.5f" % float(r["t_s"])]
                        vals += ["%.6g" % noisy(rng, c, float(r[c])) for c in CYCLE_COLUMNS]
                        f.write("\t".join(vals) + "\n")
                meas += HIDDEN6_CYCLES_MEAS.replace("[measurement.step]", "[measurement.step_%d]"
                                                    % speed).replace(
                    "file = step.txt", "file = step_%d.txt\nset = operating.speed_rpm=%d" % (
                        speed, speed)).replace("at 1180 rpm", "from %d rpm" % speed).format(
                    n=HIDDEN6_CYCLES)
            run = "\n[run]\ncycles = %d\n" % HIDDEN6_CYCLES
            data = ("its load step of 10 -> 75 %% in 1.3 s at 1180 rpm (the paper's nominal "
                    "step, Fig. 3) recorded cycle by cycle for the first %d cycles (`step.txt`: "
                    "speed, rack, boost, exhaust manifold pressure, turbocharger speed, T_em "
                    "and cylinder 1's pmax, as the shipped `data/testbed/load_step_10_75.txt`)."
                    % HIDDEN6_CYCLES)
            for speed in HIDDEN6_STEPS.get(name, []):
                data += (" The same step from %d rpm too (`step_%d.txt`, the measurement "
                         "step_%d: the case with operating.speed_rpm = %d), one of the probes tdsim "
                         "diagnose tries for a step: the case at 1.25 x its speed." % (
                             speed, speed, speed, speed))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    with open(os.path.join(out, "case.ini"), "w") as f:
        base = os.path.relpath(os.path.abspath(BASE), os.path.abspath(out))
        cc, kc = HIDDEN6_CASE["friction.c1"], HIDDEN6_CASE["combustion.k1"]
        f.write(HIDDEN6_CASE_INI.format(name=name, base=base, run=run, c1=cc[0], k1=kc[0],
                                        c1lo=cc[1], c1hi=cc[2], k1lo=kc[1], k1hi=kc[2],
                                        meas=meas))
    whats = {"none": "nothing: the engine is the model's, but for the nuisance deviations",
             "constant": "a wrong constant: the aftercooler's effectiveness, its constant "
                         "term aftercooler.b1 of eq. 9c (the case: 0.55), as if fouled",
             "turbo_efficiency": "a wrong constant: the turbine's efficiency scaling "
                                 "turbine.eff_scale (the case: 1, the map as it is)",
             "injector_fault": "the effect `injector_fault` of tdsim's library on cylinder 4 "
                               "only (its pump element delivers less fuel)",
             "boost_leak_small": "the effect `boost_leak` of tdsim's library, a smaller leak "
                                 "than boost_leak6_step's"}
    intro = textwrap.fill(
        "A test bed made by tdsim for `tdsim diagnose` (see `../README.md`): the six-cylinder "
        "MWM TbRHS 518S with its turbocharger (`%s`), %s Every value carries the sensor noise "
        "the case's sigmas state (one standard deviation: %s).  The engine's case's "
        "adaptive solver (the default) made it and the case uses it.  The engine on the test "
        "bed differs from the case (`case.ini`) in:" % (BASE, data, ", ".join(
            "%s %s" % (c, ("%g %%" % (100 * noise_of(c)[1])) if noise_of(c)[1] else
                       "%g" % noise_of(c)[0])
            for c in (POINT_COLUMNS[:5] + ["pmax_bar_cyl1", "imep_bar_cyl1"]
                      if kind == "points" else CYCLE_COLUMNS))), width=96,
        break_on_hyphens=False)
    with open(os.path.join(out, "README.md"), "w") as f:
        f.write(HIDDEN6_README.format(
            name=name, what=whats.get(what, "the effect `%s` of tdsim's library" % what),
            intro=intro, mag=mag, nuis=NUISANCE, c1=c1,
            c1c=HIDDEN6_CASE["friction.c1"][0], k1=k1, k1c=HIDDEN6_CASE["combustion.k1"][0],
            seed=seed))
    manifest[name] = ({"turbo_efficiency": "constant", "boost_leak_small": "boost_leak"}.get(
        what, what), kind, cand)


def gen_hidden(a):
    if not os.access(a.tdsim, os.X_OK):
        sys.exit("gen_testbed: %s not found (run make first)" % a.tdsim)
    root = "data/testbed/hidden"
    every = [(n, w, "traces", s) for n, w, s in HIDDEN_SETS] + HIDDEN6_SETS
    sets = every if a.hidden == "all" else [s for s in every if s[0] == a.hidden]
    if not sets:
        sys.exit("gen_testbed: no hidden set %s (%s)" % (a.hidden,
                                                         ", ".join(s[0] for s in every)))
    mpath = os.path.join(root, "MANIFEST.csv")
    manifest = {}
    if os.path.exists(mpath):
        for r in read_rows(mpath):
            manifest[r["set"]] = (r["hidden"], r["kind"], r.get("candidate", ""))
    for name, what, kind, seed in sets:
        s = seed if a.hidden == "all" or a.seed == 518 else a.seed
        out = a.out if (a.out and a.hidden != "all") else os.path.join(root, name)
        if kind == "traces":
            gen_hidden_set(a, name, what, s, out, manifest)
        else:
            gen_hidden6_set(a, name, what, kind, s, out, manifest)
        print("gen_testbed: wrote %s (hidden %s, seed %d)" % (out, what, s))
    if not a.out or a.hidden == "all":
        os.makedirs(root, exist_ok=True)
        with open(mpath, "w") as f:
            f.write("set,hidden,kind,candidate\n")
            for name in sorted(manifest):
                f.write("%s,%s,%s,%s\n" % ((name,) + manifest[name]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=None)
    ap.add_argument("--seed", type=int, default=518)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--effect", choices=sorted(EFFECTS), default="none")
    ap.add_argument("--hidden", default=None, help="a set of HIDDEN_SETS, or all")
    ap.add_argument("--tdsim", default="build/tdsim")
    a = ap.parse_args()
    if a.hidden:
        return gen_hidden(a)
    out = a.out or ("data/testbed" if a.effect == "none" else "data/testbed_" + a.effect)
    if not os.access(a.tdsim, os.X_OK):
        sys.exit("gen_testbed: %s not found (run make first)" % a.tdsim)
    os.makedirs(out, exist_ok=True)
    for s in TRUE:
        k, v = s.split("=")
        TRUE_SETS[k] = v
    rng = random.Random(a.seed)
    work = tempfile.mkdtemp(prefix="tdsim_testbed_")
    try:
        t = Tdsim(a.tdsim, TRUE + EFFECTS[a.effect], work)
        gen_points(t, rng, out, a.jobs)
        gen_cycles(t, rng, out)
        gen_traces(t, rng, out, a.jobs)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print("gen_testbed: wrote %s (effect %s, seed %d)" % (out, a.effect, a.seed))


if __name__ == "__main__":
    main()
