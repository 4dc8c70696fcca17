#!/usr/bin/env python3
"""Lab-style raw rig records with a known truth, written independently of atiim.

SYNTHETIC. This writer knows nothing of `src/synth/records.rs`: it is the check that
`atiim import` reads records as a lab writes them, not as the project writes them.
The only thing it takes from the project is the forward model, by calling
`atiim simulate --json` at each run's actual set-point, so that the truth of every
run is the model's own steady force there.

What it writes into OUT (every file says it is synthetic):

  compounds.toml          a copy of datasets/materials/compounds.toml
  maps/mapNNN.csv         one Tekscan ASCII export per run (its own patch model,
                          below), Σp·A equal to the run's actual load
  records/runNNN.tdx      TYDEX, standard channel names (RUNTIME, FX, FZW, VX,
                          WHROTSPD, TC1, TC2) in kN, km/h, rpm, °C, a **CONSTANTS
                          block (INFLPRES, RE) and FACTOR MEASOFFSET PHYSOFFSET on
                          some channel lines
  records/runNNN.csv      semicolon-delimited, German column names with their unit
                          in the name (`Zeit [s];Fx [kN];…`), no units row
  records/runNNN.txt      tab-delimited, English names and a units row (N, m/s,
                          rad/s, K)
  recipe.toml             the import recipe (docs/formats.md "An import recipe")
                          for every run but the unit-slip record; its TYDEX runs
                          give no channel map (the standard names are the map)
  recipe-unitslip.toml    the same plus the unit-slip record
  truth.json              the true inputs per tire and every run's actual
                          set-point, model force, scatter draw and file

The design (defaults): tires B and G; conditions c1 (5.6 kN, 193 kPa, tire and ice
at −10 °C), c3 (4 kN, 144.8 kPa, tire and ice at −1 °C) and c4 (5.6 kN, 193 kPa,
−1 °C) at 0.06 m/s, c3 run twice (replicates a and b); slips 0 (free rolling), ±2, ±4, ±8, ±12 and ±20 %. Each run's
actual set-point is off the nominal by a normal draw (load 1 %, speed 0.5 %,
temperatures 0.2 K, slip 0.1 % keeping the mode's sign); its steady F_x is the
model's brush force there (less f_rr·F_z when free rolling) times (1 + ε), ε of
σ 2.5 % (run-to-run scatter; the draws standardised to exactly that σ). The time series: a start-up transient (F_z, V, slip
and F_x rise to their steady values within about 2 s), AR(1) noise on F_x (σ 0.3 %
of F_z, 0.15 s correlation time), white noise on F_z, V, ω and the thermocouples, a
slow drift of F_z. One run (`slow_run` in truth.json) settles its F_x with τ = 6 s,
so its window mean is biased unless the import refuses or flags it; one extra
record (`unit_slip_run`) writes F_x in kN under a header that says N.

Usage: python3 tools/labgen.py --out DIR [--atiim BIN] [--seed N] [--hz HZ]
       [--duration S] [--conditions c1,c3,c4] [--between-run-rel R]
       [--recipe-keys nominal,condition,repeatability] [--tydex-factor-only]
Python 3 and numpy only. The same arguments give the same files.
"""

import argparse
import concurrent.futures
import json
import math
import os
import shutil
import subprocess
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# The true inputs (chosen, not measured): those of datasets/designs/rig-table3.toml
# for B and G, so this check and the shipped campaign test the same point.
TRUTH = {
    "B": {"f": 5e-3, "d": 7.5e-3, "gradz": 0.35, "l": 6.5e-6, "k_t": 2.5e7, "f_rr": 0.012},
    "G": {"f": 5e-3, "d": 7.5e-3, "gradz": 0.30, "l": 5.0e-6, "k_t": 2.0e7, "f_rr": 0.010},
}

# label, load N, inflation kPa, tread °C, ice °C, replicates
CONDITIONS = [
    ("c1", 5600.0, 193.0, -10.0, -10.0, 1),
    ("c3", 4000.0, 144.8, -1.0, -1.0, 2),
    # not in the paper's Table 3: the c1 load at c3's temperatures, a second
    # condition that melts, so that holding out one condition (cross-validation)
    # leaves melting tests to determine f and ∇z
    ("c4", 5600.0, 193.0, -1.0, -1.0, 1),
]
SPEED = 0.06  # m/s
SLIPS = [0.02, 0.04, 0.08, 0.12, 0.20]
R_E = 0.300  # m, effective rolling radius (the TYDEX constant RE)

# The lab's errors
SETPOINT = {"load_rel": 0.01, "speed_rel": 0.005, "temp_K": 0.2, "slip_abs": 0.001}
BETWEEN_RUN_REL = 0.025
FX_NOISE_REL_FZ = 0.003  # AR(1) σ as a fraction of F_z
FX_NOISE_TAU_S = 0.15
FZ_NOISE_REL = 0.002
V_NOISE_REL = 0.0005
OMEGA_NOISE_REL = 0.0005
TC_NOISE_K = 0.03
TAU_SETTLE_S = 0.5  # F_z, V, slip and thermocouples at start-up
TAU_FX_S = 0.6
TAU_FX_SLOW_S = 6.0

# Tekscan pad: 0.84 cm sensels, as the rig's 3150 sensor
SENSEL_M = 0.0084
MAP_ROWS, MAP_COLS = 36, 30


def sig(x, n=6):
    return float(f"{x:.{n}g}")


# ----------------------------------------------------------------------------- maps

def patch_map(rng, load_n, inflation_kpa, slip):
    """A contact patch of its own model: a super-ellipse of area F_z/(1.1 p), a
    pressure rising toward the centre, biased toward the leading edge (row 0) with
    slip, 3 % sensel noise, blank at or below 3 kPa, scaled so Σp·A = F_z. kPa."""
    area = load_n / (1.1 * inflation_kpa * 1e3)
    half_w = 0.070 if load_n > 5000 else 0.062  # m, half the tread's width
    n = 4.0
    shape = math.gamma(1 + 1 / n) ** 2 / math.gamma(1 + 2 / n)  # area = 4ab·shape
    half_l = area / (4 * half_w * shape)
    x = (np.arange(MAP_ROWS) - (MAP_ROWS - 1) / 2) * SENSEL_M  # + toward row 0's side
    y = (np.arange(MAP_COLS) - (MAP_COLS - 1) / 2) * SENSEL_M
    X, Y = np.meshgrid(-x, y, indexing="ij")  # row 0 at +x: the leading edge
    r = np.abs(X / half_l) ** n + np.abs(Y / half_w) ** n
    inside = r < 1.0
    bias = 1.0 + 2.5 * abs(slip) * X / half_l
    p = np.where(inside, np.sqrt(np.clip(1.0 - r, 0, None)) ** 0.6 * np.clip(bias, 0.2, None), 0.0)
    p = p * (1.0 + 0.03 * rng.standard_normal(p.shape))
    p = np.where(p > 0, p, 0.0)
    cell = SENSEL_M * SENSEL_M
    p *= load_n / (p.sum() * cell * 1e3)  # kPa
    p = np.where(p > 3.0, p, 0.0)
    p *= load_n / (p.sum() * cell * 1e3)
    return np.round(p, 2)


def write_map(path, p, run_name):
    lines = [
        "DATA_TYPE MAP",
        "VERSION 7.50-09P (SYNTHETIC: tools/labgen.py)",
        "HARDWARE HSIII",
        "MAP_VERSION 1",
        f"FILENAME {run_name}.fsx",
        "SENSOR_TYPE 3150",
        f"ROWS {p.shape[0]}",
        f"COLS {p.shape[1]}",
        "ROW_SPACING 0.84 cm",
        "COL_SPACING 0.84 cm",
        "SENSEL_AREA 0.7056 cm2",
        "NOISE_THRESHOLD 3",
        "SECONDS_PER_FRAME 0.01",
        "SCALE_FACTOR 1",
        "EXPONENT 1",
        "SATURATION_PRESSURE 1241",
        "START_FRAME 1",
        "END_FRAME 1",
        "UNITS kPa",
        "MIRROR_ROW 0",
        "MIRROR_COL 0",
        "ASCII_DATA @@",
        "",
        "Frame 1",
    ]
    for row in p:
        lines.append(",".join("B" if v <= 0 else f"{v:.2f}" for v in row) + ",")
    lines.append("")
    with open(path, "w", encoding="utf-8", newline="\r\n") as fh:
        fh.write("\n".join(lines))


# ----------------------------------------------------------------------- the model

def simulate(atiim, compounds, run):
    """The model's brush force and mean rise at the run's actual set-point."""
    t = TRUTH[run["tire"]]
    cmd = [
        atiim, "simulate", "--map", run["map_path"], "--compounds", compounds,
        "--tire", run["tire"], "--speed", repr(run["speed_mps"]), "--slip", repr(run["slip"]),
        "--ice-temp", repr(run["ice_temp_C"]), "--tire-temp", repr(run["tire_temp_C"]),
        "--load", repr(run["load_N"]), "--scale-to-load",
        "--f", repr(t["f"]), "--d", repr(t["d"]), "--gradz", repr(t["gradz"]),
        "--l", repr(t["l"]), "--k-t", repr(t["k_t"]), "--f-rr", repr(t["f_rr"]),
        "--observation", "brush", "--json",
    ]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"labgen: atiim simulate failed for {run['name']}:\n{' '.join(cmd)}\n{out.stderr}")
    rec = json.loads(out.stdout)
    fx = rec["fx_brush_N"]
    if fx is None:
        sys.exit(f"labgen: simulate gave no fx_brush_N for {run['name']}")
    if run["mode"] == "free_rolling":
        fx -= t["f_rr"] * run["load_N"]  # docs/model.md §10: rolling resistance
    return fx, rec["dT_mean_C"], rec["n_wet_cells"]


# ---------------------------------------------------------------------- time series

def series(rng, run, hz, duration):
    """The run's samples in SI (s, N, N, m/s, rad/s, °C, °C)."""
    n = int(round(hz * duration))
    dt = 1.0 / hz
    t = np.arange(n) * dt
    rise = 1.0 - np.exp(-t / TAU_SETTLE_S)
    fz_ss, v_ss, s_ss = run["load_N"], run["speed_mps"], run["slip"]
    drift = 0.003 * fz_ss * (t / duration - 0.5)
    fz = fz_ss * (0.85 + 0.15 * rise) + drift + FZ_NOISE_REL * fz_ss * rng.standard_normal(n)
    v_true = v_ss * (0.3 + 0.7 * rise)
    slip = s_ss * rise
    omega = v_true * (1.0 + slip) / R_E * (1.0 + OMEGA_NOISE_REL * rng.standard_normal(n))
    v = v_true * (1.0 + V_NOISE_REL * rng.standard_normal(n))
    tau_fx = TAU_FX_SLOW_S if run["slow"] else TAU_FX_S
    phi = math.exp(-dt / FX_NOISE_TAU_S)
    e = rng.standard_normal(n) * FX_NOISE_REL_FZ * fz_ss * math.sqrt(1 - phi * phi)
    ar = np.empty(n)
    ar[0] = e[0] / math.sqrt(1 - phi * phi)
    for i in range(1, n):
        ar[i] = phi * ar[i - 1] + e[i]
    fx = run["fx_run_N"] * (1.0 - np.exp(-t / tau_fx)) + ar
    base = run["ice_temp_C"]
    off = 0.04 * rng.standard_normal()
    tc1 = base + run["dT_C"] * rise + off + TC_NOISE_K * rng.standard_normal(n)
    tc2 = base + run["dT_C"] * rise - off + TC_NOISE_K * rng.standard_normal(n)
    return t, fx, fz, v, omega, tc1, tc2


def write_tydex(path, run, cols, seed, factor_only=False):
    t, fx, fz, v, omega, tc1, tc2 = cols
    # FX as kN, written as counts of 0.01 N (FACTOR 1e-5 kN); TC as counts of
    # 0.01 K about −20 °C (FACTOR 0.01, PHYSOFFSET −20); FZW in kN with explicit
    # zero offsets; VX in km/h; WHROTSPD in rpm.
    lines = [
        "**HEADER",
        "RELEASE    TYDEX format 1.3",
        f"MEASID     {run['name']}",
        "SUPPLIER   Ice Tribology Lab (SYNTHETIC: tools/labgen.py)",
        "DATE       22-Dec-2026",
        f"TIRE       {run['tire']}",
        "**COMMENTS",
        f"SYNTHETIC record written by tools/labgen.py (seed {seed}): generated, not measured.",
        f"Run {run['name']}: tire {run['tire']}, condition {run['condition']}, {run['mode']}, nominal slip {run['nominal_slip']}.",
        "**CONSTANTS",
        f"INFLPRES   Inflation pressure                 kPa       {run['inflation_kPa']:.1f}",
        f"RE         Effective rolling radius           m         {R_E:.3f}",
        "**MEASURCHANNELS",
        "RUNTIME    Running time                       s         1",
        "FX         Longitudinal force                 kN        1.0E-5  0  0",
        "FZW        Vertical force                     kN        1  0  0",
        "VX         Longitudinal velocity              km/h      1",
        "WHROTSPD   Wheel rotational speed             rpm       1",
        "TC1        Tread thermocouple 1               degC      0.01  0  -20",
        "TC2        Tread thermocouple 2               degC      0.01  0  -20",
        "**MEASURDATA",
    ]
    def tcraw(x):
        return round(x * 100) if factor_only else round((x + 20) * 100)

    if factor_only:  # NAME description UNIT FACTOR only: offsets taken out of the data
        lines = [ln.replace("  0  0", "").replace("0.01  0  -20", "0.01") for ln in lines]
    for i in range(len(t)):
        lines.append(
            f"{t[i]:9.3f} {round(fx[i] * 100):9d} {fz[i] / 1e3:9.5f} {v[i] * 3.6:9.6f} "
            f"{omega[i] * 60 / (2 * math.pi):9.6f} {tcraw(tc1[i]):6d} {tcraw(tc2[i]):6d}"
        )
    lines.append("**END")
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")


SEMI_COLS = ["Zeit [s]", "Fx [kN]", "Fz [kN]", "v [km/h]", "n [1/min]", "TE1 [°C]", "TE2 [°C]"]
SEMI_UNITS = ["s", "kN", "kN", "km/h", "1/min", "°C", "°C"]
UNITSLIP_COLS = ["Zeit [s]", "Fx [N]", "Fz [N]", "v [km/h]", "n [1/min]", "TE1 [°C]", "TE2 [°C]"]
UNITSLIP_UNITS = ["s", "N", "N", "km/h", "1/min", "°C", "°C"]
TAB_COLS = ["Time", "Fx", "Fz", "Speed", "WheelSpeed", "TreadTemp1", "TreadTemp2"]
TAB_UNITS = ["s", "N", "N", "m/s", "rad/s", "K", "K"]


def write_semicolon(path, run, cols, seed, unit_slip=False):
    t, fx, fz, v, omega, tc1, tc2 = cols
    t0 = 100.0  # the lab's clock
    head = UNITSLIP_COLS if unit_slip else SEMI_COLS
    lines = [
        f"# SYNTHETIC record written by tools/labgen.py (seed {seed}): generated, not measured.",
        f"# Versuch {run['name']}: Reifen {run['tire']}, {run['condition']}, {run['mode']}",
        ";".join(head),
    ]
    for i in range(len(t)):
        fz_w = f"{fz[i]:.2f}" if unit_slip else f"{fz[i] / 1e3:.5f}"
        # the unit slip: F_x in kN under the "N" header (the F_z column is in N)
        lines.append(
            f"{t0 + t[i]:.3f};{fx[i] / 1e3:.5f};{fz_w};{v[i] * 3.6:.6f};"
            f"{omega[i] * 60 / (2 * math.pi):.6f};{tc1[i]:.2f};{tc2[i]:.2f}"
        )
    with open(path, "w", encoding="utf-8", newline="\r\n") as fh:
        fh.write("\n".join(lines) + "\n")


def write_tab(path, run, cols, seed):
    t, fx, fz, v, omega, tc1, tc2 = cols
    lines = [
        f"# SYNTHETIC record written by tools/labgen.py (seed {seed}): generated, not measured.",
        f"# run {run['name']}: tire {run['tire']}, {run['condition']}, {run['mode']}",
        "\t".join(TAB_COLS),
        "\t".join(TAB_UNITS),
    ]
    for i in range(len(t)):
        lines.append(
            f"{t[i]:.4f}\t{fx[i]:.2f}\t{fz[i]:.2f}\t{v[i]:.7f}\t{omega[i]:.7f}\t"
            f"{tc1[i] + 273.15:.2f}\t{tc2[i] + 273.15:.2f}"
        )
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")


# --------------------------------------------------------------------------- recipe

def toml_str(s):
    return json.dumps(s, ensure_ascii=False)


def run_block(run, keys, tydex_channels):
    kind = run["kind"]
    lines = [
        "[[run]]",
        f"test_id = {toml_str(run['name'])}",
        f"tire = {toml_str(run['tire'])}",
        f"mode = {toml_str(run['mode'])}",
        f"record = {toml_str(run['record'])}",
        f"map = {toml_str(run['map'])}",
        f"inflation_kPa = {run['inflation_kPa']}",
        f"tire_temp_C = {run['tire_temp_C']:.2f}",
        f"ice_temp_C = {run['ice_temp_C']:.2f}",
        f"thermocouple_base_C = {run['ice_temp_C']:.2f}",
    ]
    if kind == "tydex":  # the standard names are the map, unless told otherwise
        if tydex_channels:
            lines.append('channels = { time = "RUNTIME", fx = "FX", fz = "FZW", v = "VX", '
                         'omega = "WHROTSPD", thermocouples = ["TC1", "TC2"] }')
    elif kind == "semicolon":
        cols = UNITSLIP_COLS if run["unit_slip"] else SEMI_COLS
        units = UNITSLIP_UNITS if run["unit_slip"] else SEMI_UNITS
        lines.append(
            f"channels = {{ time = {toml_str(cols[0])}, fx = {toml_str(cols[1])}, fz = {toml_str(cols[2])}, "
            f"v = {toml_str(cols[3])}, omega = {toml_str(cols[4])}, "
            f"thermocouples = [{toml_str(cols[5])}, {toml_str(cols[6])}] }}")
        lines.append("units = { " + ", ".join(f"{toml_str(c)} = {toml_str(u)}" for c, u in zip(cols, units)) + " }")
    else:
        lines.append('channels = { time = "Time", fx = "Fx", fz = "Fz", v = "Speed", '
                     'omega = "WheelSpeed", thermocouples = ["TreadTemp1", "TreadTemp2"] }')
    if "condition" in keys:
        lines.append(f"condition = {toml_str(run['condition'])}")
    if "nominal" in keys:
        lines.append(
            f"nominal = {{ load_N = {run['nominal_load_N']}, speed_mps = {SPEED}, "
            f"inflation_kPa = {run['inflation_kPa']}, tire_temp_C = {run['nominal_tire_temp_C']}, "
            f"ice_temp_C = {run['nominal_ice_temp_C']} }}")
    return "\n".join(lines)


def write_recipe(path, runs, keys, seed, hz, duration, between, tydex_channels):
    words = {"c1": "c1 (5.6 kN, 193 kPa, tire and ice at -10 °C)",
             "c3": "c3 (4 kN, 144.8 kPa, -1 °C, run twice)",
             "c4": "c4 (5.6 kN, 193 kPa, -1 °C)"}
    present = sorted({r["condition"] for r in runs})
    conds = ", ".join(words[c] for c in present)
    head = f"""# SYNTHETIC lab-style raw records, written by tools/labgen.py (seed {seed}); not
# generated by atiim's own writer (src/synth/records.rs). Import with
#   atiim import {os.path.basename(path)} --out DIR
name = "lab-bg"
description = "SYNTHETIC. Lab-style raw records of tires B and G at 0.06 m/s (tools/labgen.py, seed {seed}): {conds}; slips 0, ±2, ±4, ±8, ±12, ±20 %; each run at its actual set-point (load ±1 %, speed ±0.5 %, temperatures ±0.2 K, slip ±0.1 %), its force the model's brush force there off by a {100 * between:g} % run-to-run scatter; {hz:g} Hz, {duration:g} s, TYDEX (kN, km/h, rpm), semicolon (kN, km/h, 1/min) and tab (N, m/s, rad/s, K) files."
compounds = "compounds.toml"
synthetic = true
leading_edge = "first_row"
slip_convention = "traction_positive"

[defaults]
r_e_m = {R_E}
fx_resolution_N = 0.01
thermocouple_resolution_C = 0.01
window = {{ settling_s = 3.0, fz_rel = 0.02, v_rel = 0.02, slip_abs = 0.005, min_duration_s = 10.0 }}
"""
    if "repeatability" in keys:
        # stated relative to the force, as the scatter was drawn (docs/formats.md)
        head += f"repeatability = {{ rel = {sig(between, 3)} }}\n"
    truth = "\n".join(
        f"[truth.{tire}]\n" + "\n".join(f"{k} = {v!r}" for k, v in vals.items())
        for tire, vals in TRUTH.items()
    )
    synthesis = (
        "[synthesis]\n"
        f'generator = "tools/labgen.py"\nseed = {seed}\nsample_rate_Hz = {hz!r}\nduration_s = {duration!r}\n'
        f"setpoint_load_rel = {SETPOINT['load_rel']}\nsetpoint_speed_rel = {SETPOINT['speed_rel']}\n"
        f"setpoint_temp_K = {SETPOINT['temp_K']}\nsetpoint_slip_abs = {SETPOINT['slip_abs']}\n"
        f"between_run_rel = {between}\nfx_noise_rel_fz = {FX_NOISE_REL_FZ}\n"
        'observation = "brush"\n'
    )
    body = "\n\n".join(run_block(r, keys, tydex_channels) for r in runs)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(head + "\n" + truth + "\n\n" + synthesis + "\n" + body + "\n")


# ----------------------------------------------------------------------------- main

def design(labels):
    """The runs in the order a lab would run them."""
    runs = []
    for tire in TRUTH:
        for label, load, infl, ttire, tice, reps in CONDITIONS:
            if label not in labels:
                continue
            for rep in range(reps):
                cond = label + ("ab"[rep] if reps > 1 else "")
                points = [("free_rolling", 0.0)]
                for s in SLIPS:
                    points += [("braking", -s), ("traction", s)]
                for mode, s in points:
                    tag = "fr" if mode == "free_rolling" else f"{'b' if s < 0 else 't'}{round(abs(s) * 100):02d}"
                    runs.append({
                        "name": f"{tire}-{cond}-{tag}", "tire": tire, "condition": label,
                        "replicate": rep + 1, "mode": mode, "nominal_slip": s,
                        "nominal_load_N": load, "inflation_kPa": infl,
                        "nominal_tire_temp_C": ttire, "nominal_ice_temp_C": tice,
                        "slow": False, "unit_slip": False,
                    })
    return runs


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--atiim", default=os.path.join(ROOT, "target", "release", "atiim"))
    ap.add_argument("--compounds", default=os.path.join(ROOT, "datasets", "materials", "compounds.toml"))
    ap.add_argument("--seed", type=int, default=20261222)
    ap.add_argument("--hz", type=float, default=50.0)
    ap.add_argument("--duration", type=float, default=36.0)
    ap.add_argument("--recipe-keys", default="nominal,condition,repeatability",
                    help="the recipe's optional run keys to write, of nominal, condition, repeatability "
                         "(default all three; empty for an importer without them)")
    ap.add_argument("--conditions", default="c1,c3,c4",
                    help="the conditions to run, of c1, c3 (run twice), c4 (default all three)")
    ap.add_argument("--between-run-rel", type=float, default=BETWEEN_RUN_REL,
                    help="σ of the run-to-run scatter ε, relative to the force (default 0.025)")
    ap.add_argument("--tydex-factor-only", action="store_true",
                    help="TYDEX channel lines without MEASOFFSET PHYSOFFSET, and a channel map for the TYDEX runs "
                         "(for an importer that reads only FACTOR and knows no standard names)")
    a = ap.parse_args()
    keys = {k for k in a.recipe_keys.split(",") if k}
    unknown = keys - {"nominal", "condition", "repeatability"}
    if unknown:
        sys.exit(f"labgen: unknown --recipe-keys {sorted(unknown)}")
    if not (10 <= a.hz <= 1000 and 20 <= a.duration <= 600):
        sys.exit("labgen: --hz must be in [10, 1000] and --duration in [20, 600] s")
    if not os.access(a.atiim, os.X_OK):
        sys.exit(f"labgen: no atiim binary at {a.atiim} (build it, or give --atiim)")

    out = os.path.abspath(a.out)
    for sub in ("maps", "records"):
        os.makedirs(os.path.join(out, sub), exist_ok=True)
    compounds = os.path.join(out, "compounds.toml")
    shutil.copyfile(a.compounds, compounds)
    rng = np.random.default_rng(a.seed)

    labels = [c for c in a.conditions.split(",") if c]
    known = [c[0] for c in CONDITIONS]
    if not labels or any(c not in known for c in labels):
        sys.exit(f"labgen: --conditions must be some of {','.join(known)}")
    runs = design(labels)
    # the slowly settling run and the unit-slip record (an extra run of its own)
    slow = next(r for r in runs if r["name"] == "G-c1-t12")
    slow["slow"] = True
    extra = dict(next(r for r in runs if r["name"] == "B-c1-b08"))
    extra.update(name="B-c1-b08-x", unit_slip=True)
    runs.append(extra)

    # The run-to-run scatter: normal draws standardised to mean 0 and σ exactly
    # --between-run-rel, so that the campaign holds the scatter it says it holds
    # (a sample of 89 draws alone is off its σ by 8 % at one standard deviation).
    z = rng.standard_normal(len(runs))
    z = (z - z.mean()) / z.std()
    kinds = ["tydex", "semicolon", "tydex", "tab"]
    for k, r in enumerate(runs, start=1):
        r["number"] = k
        r["kind"] = "semicolon" if r["unit_slip"] else kinds[(k - 1) % len(kinds)]
        ext = {"tydex": "tdx", "semicolon": "csv", "tab": "txt"}[r["kind"]]
        r["record"] = f"records/run{k:03d}.{ext}"
        r["map"] = f"maps/map{k:03d}.csv"
        r["map_path"] = os.path.join(out, r["map"])
        # the actual set-point
        r["load_N"] = r["nominal_load_N"] * (1 + SETPOINT["load_rel"] * rng.standard_normal())
        r["speed_mps"] = SPEED * (1 + SETPOINT["speed_rel"] * rng.standard_normal())
        r["tire_temp_C"] = r["nominal_tire_temp_C"] + SETPOINT["temp_K"] * rng.standard_normal()
        r["ice_temp_C"] = min(r["nominal_ice_temp_C"] + SETPOINT["temp_K"] * rng.standard_normal(), -0.05)
        # the recipe states the temperatures to 0.01 K: the model is evaluated there
        r["tire_temp_C"] = round(r["tire_temp_C"], 2)
        r["ice_temp_C"] = round(r["ice_temp_C"], 2)
        s = r["nominal_slip"] + SETPOINT["slip_abs"] * rng.standard_normal()
        if r["mode"] == "braking":
            s = min(s, -1e-4)
        elif r["mode"] == "traction":
            s = max(s, 1e-4)
        r["slip"] = s
        r["eps"] = a.between_run_rel * z[k - 1]
        write_map(r["map_path"], patch_map(rng, r["load_N"], r["inflation_kPa"], s), r["name"])

    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(lambda r: simulate(a.atiim, compounds, r), runs))
    for r, (fx, dt, wet) in zip(runs, results):
        r["fx_model_N"] = fx
        r["fx_run_N"] = fx * (1 + r["eps"])
        r["dT_C"] = dt
        r["n_wet_cells"] = wet

    for r in runs:
        cols = series(rng, r, a.hz, a.duration)
        path = os.path.join(out, r["record"])
        if r["kind"] == "tydex":
            write_tydex(path, r, cols, a.seed, factor_only=a.tydex_factor_only)
        elif r["kind"] == "semicolon":
            write_semicolon(path, r, cols, a.seed, unit_slip=r["unit_slip"])
        else:
            write_tab(path, r, cols, a.seed)

    good = [r for r in runs if not r["unit_slip"]]
    write_recipe(os.path.join(out, "recipe.toml"), good, keys, a.seed, a.hz, a.duration, a.between_run_rel,
                 a.tydex_factor_only)
    write_recipe(os.path.join(out, "recipe-unitslip.toml"), runs, keys, a.seed, a.hz, a.duration, a.between_run_rel,
                 a.tydex_factor_only)

    fields = ["name", "number", "tire", "condition", "replicate", "mode", "kind", "record", "map",
              "nominal_slip", "nominal_load_N", "nominal_tire_temp_C", "nominal_ice_temp_C",
              "inflation_kPa", "load_N", "speed_mps", "slip", "tire_temp_C", "ice_temp_C",
              "fx_model_N", "eps", "fx_run_N", "dT_C", "n_wet_cells", "slow", "unit_slip"]
    truth = {
        "synthetic": True,
        "generator": "tools/labgen.py",
        "seed": a.seed,
        "sample_rate_Hz": a.hz,
        "duration_s": a.duration,
        "r_e_m": R_E,
        "between_run_rel": a.between_run_rel,
        "recipe_keys": sorted(keys),
        "tires": TRUTH,
        "slow_run": {"test_id": slow["name"], "record": slow["record"], "tau_s": TAU_FX_SLOW_S},
        "unit_slip_run": {"test_id": extra["name"], "record": extra["record"]},
        "runs": [{k: r[k] for k in fields} for r in runs],
    }
    with open(os.path.join(out, "truth.json"), "w", encoding="utf-8") as fh:
        json.dump(truth, fh, indent=1, ensure_ascii=False)
        fh.write("\n")
    print(f"labgen: {len(runs)} records ({len(good)} in recipe.toml) in {out}")


if __name__ == "__main__":
    main()
