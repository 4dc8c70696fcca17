"""Calibrate one tire with SciPy over `atiim.simulate`, the way `atiim fit` does.

The residuals are those of the crate's fit (docs/model.md §7): for each test of the
tire, (μ_total·F_z − |F_x|)/σ_F on the test's map at its speed, slip and
temperatures, and (ΔT̄ − ΔT_meas)/σ_T where a thermocouple reading exists; the
inputs f, d, ∇z, l are fitted in ln θ within the experiment's bounds, the model's
other inputs (μ_s, β, the thermal reading) as the experiment's [model] table sets
them. Run from the repository's root:

    python python/examples/least_squares.py            # tire B of experiments/outdoor.toml

and compare with `atiim fit experiments/outdoor.toml` (reports/outdoor/fit.json).

It needs SciPy besides the module (`pip install scipy`); `import atiim` alone does not.
"""

from __future__ import annotations

import os
import sys
from typing import Dict, List, Sequence

import numpy as np
from scipy.optimize import least_squares

import atiim

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))

# experiments/outdoor.toml: its campaign, [model] table and [parameters] (init, bounds)
CAMPAIGN = os.path.join(ROOT, "datasets", "campaigns", "outdoor")
MODEL = dict(thermal="plane-source", mu_s=0.1, beta=1.0, film="approx")
START = {"f": 0.1, "d": 3e-3, "gradz": 0.6, "l": 2e-5}
BOUNDS = {"f": (1e-3, 1.0), "d": (1e-5, 5e-2), "gradz": (0.05, 1.5), "l": (5e-7, 5e-5)}


def tire_problem(campaign: str, tire: str):
    """The tire's tests with their maps read once."""
    camp = atiim.read_campaign(campaign)
    t = {k: np.asarray(camp.tests[k]) for k in camp.tests.keys()} if isinstance(camp.tests, dict) else {
        k: np.asarray(camp.tests[k]) for k in camp.tests.columns
    }
    rows = [i for i, name in enumerate(t["tire"]) if name == tire]
    maps: Dict[str, atiim.Map] = {}
    tests = []
    for i in rows:
        path = t["map"][i]
        if path not in maps:
            maps[path] = atiim.read_map(path, leading_edge=camp.leading_edge)
        tests.append(
            dict(
                map=maps[path],
                speed=float(t["speed_mps"][i]),
                slip=float(t["slip"][i]),
                ice_temp=float(t["ice_temp_C"][i]),
                tire_temp=float(t["tire_temp_C"][i]),
                load=float(t["load_N"][i]),
                fx=float(t["fx_N"][i]),
                sigma=float(t["fx_sigma_N"][i]),
                dt=float(t["dT_meas_C"][i]),
                dt_sigma=float(t["dT_sigma_C"][i]),
            )
        )
    return camp.compounds, tests


def residuals(z: np.ndarray, names: Sequence[str], compounds: str, tire: str, tests: List[dict]) -> np.ndarray:
    theta = dict(zip(names, np.exp(z)))
    force, thermo = [], []
    for t in tests:
        s = atiim.simulate(
            t["map"],
            compounds=compounds,
            tire=tire,
            speed=t["speed"],
            slip=t["slip"],
            ice_temp=t["ice_temp"],
            tire_temp=t["tire_temp"],
            fields=False,
            **MODEL,
            **theta,
        )
        force.append((s["mu_total"] * t["load"] - abs(t["fx"])) / t["sigma"])
        if not np.isnan(t["dt"]):
            thermo.append((s["dT_mean_C"] - t["dt"]) / t["dt_sigma"])
    return np.array(force + thermo)


def fit_tire(tire: str = "B", campaign: str = CAMPAIGN) -> Dict[str, float]:
    """The least-squares estimate of f, d, ∇z, l for one tire (SI)."""
    compounds, tests = tire_problem(campaign, tire)
    names = list(START)
    z0 = np.log([START[n] for n in names])
    lo = np.log([BOUNDS[n][0] for n in names])
    hi = np.log([BOUNDS[n][1] for n in names])
    sol = least_squares(
        residuals,
        z0,
        bounds=(lo, hi),
        args=(names, compounds, tire, tests),
        method="trf",
        x_scale=1.0,
        xtol=1e-14,
        ftol=1e-14,
        gtol=1e-14,
        max_nfev=2000,
    )
    return dict(zip(names, np.exp(sol.x)))


if __name__ == "__main__":
    tire = sys.argv[1] if len(sys.argv) > 1 else "B"
    est = fit_tire(tire)
    ref = atiim.fit(os.path.join(ROOT, "experiments", "outdoor.toml"))
    for name, value in est.items():
        r = ref.value(tire, name)
        print(f"{name:6s} scipy {value:.10e}   atiim fit {r:.10e}   rel. diff {abs(value - r) / abs(r):.1e}")
