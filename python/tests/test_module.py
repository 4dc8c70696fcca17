"""The Python module against the command line and the shipped reports: the same
numbers (to 1e-12, bit for bit in practice), the same refusals, and enough to build
a fit on (SciPy over `atiim.simulate`)."""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import atiim

MAP = "datasets/maps/synthetic-4kN-144kPa-s010.csv"
COMPOUNDS = "datasets/materials/compounds.toml"


def leaves(x, path=""):
    """Every scalar of a JSON-like value with its path."""
    if isinstance(x, dict):
        for k, v in x.items():
            yield from leaves(v, f"{path}.{k}")
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from leaves(v, f"{path}[{i}]")
    else:
        yield path, x


def assert_same(a, b, rel=1e-12):
    la, lb = dict(leaves(a)), dict(leaves(b))
    assert la.keys() == lb.keys(), sorted(set(la) ^ set(lb))
    for k, va in la.items():
        vb = lb[k]
        if isinstance(va, float) or isinstance(vb, float):
            assert math.isclose(va, vb, rel_tol=rel, abs_tol=0.0), (k, va, vb)
        else:
            assert va == vb, (k, va, vb)


def test_fit_gives_the_shipped_report_values(root):
    # reports/outdoor/fit.json is what `atiim fit experiments/outdoor.toml` wrote;
    # the module runs the same code on the same inputs: equal to 1e-12.
    r = atiim.fit(os.path.join(root, "experiments", "outdoor.toml"))
    with open(os.path.join(root, "reports", "outdoor", "fit.json"), encoding="utf-8") as fh:
        shipped = json.load(fh)
    for tire, t in shipped["tires"].items():
        assert r.status[tire] == t["status"] == "converged"
        for name, p in t["params"].items():
            assert math.isclose(r.value(tire, name), p["value"], rel_tol=1e-12), (tire, name)
            got = r.record["tires"][tire]["params"][name]
            assert math.isclose(got["stderr"], p["stderr"], rel_tol=1e-12), (tire, name)
    # the data frame carries the same values as the record
    atiim.set_frames("dict")
    try:
        r2 = atiim.fit(os.path.join(root, "experiments", "outdoor.toml"))
    finally:
        atiim.set_frames(None)
    p = r2.params
    for i in range(len(p["name"])):
        want = shipped["tires"][p["tire"][i]]["params"][p["name"][i]]["value"]
        assert math.isclose(p["value"][i], want, rel_tol=1e-12)
    # covariance: diagonal = stderr², symmetric
    names = r.covariance_names["B"]
    c = r.covariance["B"]
    for k, n in enumerate(names):
        se = shipped["tires"]["B"]["params"][n]["stderr"]
        assert math.isclose(c[k, k], se * se, rel_tol=1e-12)
    assert np.allclose(c, c.T, rtol=1e-12, atol=0.0)
    # residuals: one force row per test (84 per tire) and one per thermocouple
    n_b = sum(1 for t in r2.residuals["tire"] if t == "B")
    assert n_b == shipped["tires"]["B"]["n_data"]


def test_simulate_equals_the_cli_json(root, atiim_bin):
    args = dict(speed=0.06, slip=-0.1, ice_temp=-1.0, f=2.6e-3, d=7.5e-3)
    out = subprocess.run(
        [atiim_bin, "simulate", "--map", MAP, "--compounds", COMPOUNDS, "--tire", "B",
         "--speed", "0.06", "--slip", "-0.1", "--ice-temp", "-1", "--f", "2.6e-3",
         "--d", "7.5e-3", "--json"],
        cwd=root, capture_output=True, text=True, check=True,
    )
    cli = json.loads(out.stdout)
    m = atiim.read_map(os.path.join(root, MAP))
    s = atiim.simulate(m, compounds=os.path.join(root, COMPOUNDS), tire="B", **args)
    assert_same(s.record, cli)
    # the map's load is Σ p·ΔA over the grid (the CLI's Σp·A)
    assert math.isclose(m.load_N, float(m.pressure.sum()) * m.dx * m.dy, rel_tol=1e-12)
    assert math.isclose(m.load_N, cli["load_from_map_N"], rel_tol=1e-12)
    # the fields agree with the averages: wet cells counted, mean ΔT over contact
    fl = s.fields
    assert int(fl["wet"].sum()) == cli["n_wet_cells"]
    assert int(fl["contact"].sum()) == cli["n_contact_cells"]
    assert math.isclose(float(np.nanmean(fl["dT"][fl["contact"]])), cli["dT_mean_C"], rel_tol=1e-9)


def test_simulate_variants_and_params_file_match_the_cli(root, atiim_bin):
    # a variant beyond the paper's reading, with inputs from a params file
    params = os.path.join(root, "reports", "rig-table3", "params.toml")
    out = subprocess.run(
        [atiim_bin, "simulate", "--map", MAP, "--compounds", COMPOUNDS, "--tire", "C",
         "--speed", "0.5", "--slip", "0.2", "--ice-temp", "-0.2", "--params", params,
         "--thermal", "plane-source", "--observation", "brush", "--weighting", "load",
         "--film", "ode", "--json"],
        cwd=root, capture_output=True, text=True, check=True,
    )
    cli = json.loads(out.stdout)
    s = atiim.simulate(
        atiim.read_map(os.path.join(root, MAP)), compounds=os.path.join(root, COMPOUNDS), tire="C",
        speed=0.5, slip=0.2, ice_temp=-0.2, params=params, thermal="plane-source",
        observation="brush", weighting="load", film="ode", fields=False,
    )
    assert s.fields is None
    assert_same(s.record, cli)


def cli_error(atiim_bin, root, args):
    out = subprocess.run([atiim_bin] + args, cwd=root, capture_output=True, text=True)
    assert out.returncode == 1, out.stderr
    line = out.stderr.strip().splitlines()[-1]
    assert line.startswith("atiim: error: ")
    return line[len("atiim: error: "):]


def test_a_bad_experiment_raises_the_cli_error_with_file_line_key(root, atiim_bin, tmp_path):
    exp = tmp_path / "bad.toml"
    campaign = os.path.join(root, "datasets", "campaigns", "outdoor")
    exp.write_text(f'name = "bad"\ncampaign = "{campaign}"\n\n[fit]\nmax_iter = 5\n')
    want = cli_error(atiim_bin, root, ["fit", str(exp)])
    with pytest.raises(atiim.AtiimError) as e:
        atiim.fit(str(exp))
    assert isinstance(e.value, ValueError)
    assert str(e.value) == want
    assert e.value.file == str(exp)
    assert e.value.line == 5
    assert e.value.key == "max_iter"


def test_simulate_refusals_are_the_cli_messages(root, atiim_bin):
    m = atiim.read_map(os.path.join(root, MAP))
    base = ["simulate", "--map", MAP, "--compounds", COMPOUNDS, "--tire", "B", "--ice-temp", "-1"]
    cases = [
        (dict(speed=0.0, slip=0.1, f=0.1, d=1e-3), ["--speed", "0", "--slip", "0.1", "--f", "0.1", "--d", "1e-3"]),
        (dict(speed=1.0, slip=1.5, f=0.1, d=1e-3), ["--speed", "1", "--slip", "1.5", "--f", "0.1", "--d", "1e-3"]),
        (dict(speed=1.0, slip=0.1, d=1e-3), ["--speed", "1", "--slip", "0.1", "--d", "1e-3"]),
        (dict(speed=1.0, slip=0.1, f=-0.1, d=1e-3), ["--speed", "1", "--slip", "0.1", "--f=-0.1", "--d", "1e-3"]),
    ]
    for kwargs, flags in cases:
        want = cli_error(atiim_bin, root, base + flags)
        with pytest.raises(atiim.AtiimError) as e:
            atiim.simulate(m, compounds=os.path.join(root, COMPOUNDS), tire="B", ice_temp=-1.0, **kwargs)
        assert str(e.value) == want, kwargs
    with pytest.raises(atiim.AtiimError, match="unknown tire `Z`"):
        atiim.simulate(m, compounds=os.path.join(root, COMPOUNDS), tire="Z", speed=1, slip=0.1, ice_temp=-1)
    with pytest.raises(atiim.AtiimError, match="thermal = `sideways`"):
        atiim.simulate(m, compounds=os.path.join(root, COMPOUNDS), tire="B", speed=1, slip=0.1,
                       ice_temp=-1, f=0.1, d=1e-3, thermal="sideways")
    bad = m.pressure.copy()
    bad[3, 3] = float("nan")
    with pytest.raises(atiim.AtiimError, match="pressure holds NaN"):
        atiim.simulate(bad, m.dx, m.dy, compounds=os.path.join(root, COMPOUNDS), tire="B", speed=1,
                       slip=0.1, ice_temp=-1, f=0.1, d=1e-3)


def test_a_grid_larger_than_the_cli_reads_is_refused(root):
    # the CLI refuses a map over 10⁶ sensels; the module took any grid (issue 31)
    big = np.zeros((1001, 1000))
    big[500, 500] = 1e5
    with pytest.raises(atiim.AtiimError, match="1001 × 1000 cells: at most 1000000"):
        atiim.simulate(big, 1e-3, 1e-3, compounds=os.path.join(root, COMPOUNDS), tire="B",
                       speed=1, slip=0.1, ice_temp=-1, f=0.1, d=1e-3)


def test_a_missing_map_names_the_file(root):
    missing = os.path.join(root, "no-such-map.csv")
    with pytest.raises(atiim.AtiimError) as e:
        atiim.read_map(missing)
    assert "no-such-map.csv" in str(e.value)
    # the file the typed error names, though it does not exist (issue 31: None)
    assert e.value.file == missing, e.value.file
    assert e.value.line is None


def test_a_failed_import_raises_with_every_error(root, tmp_path):
    # atiim.run(["import", bad]) returned False with its errors on stderr only
    # (issue 31): it raises AtiimError holding each error and the summary
    recipe = tmp_path / "recipe.toml"
    recipe.write_text(
        'name = "r"\ndescription = "x"\nsynthetic = false\ncompounds = "nowhere.toml"\nbogus = 1\n'
    )
    with pytest.raises(atiim.AtiimError) as e:
        atiim.run(["import", str(recipe), "--out", str(tmp_path / "c")])
    text = str(e.value)
    for want in ("unknown key `bogus`", 'compounds = "nowhere.toml": no such file', "no [[run]] table"):
        assert want in text, text
    assert text.splitlines()[-1].endswith("3 errors in the recipe; nothing imported"), text
    assert e.value.file == str(recipe), e.value.file
    assert not (tmp_path / "c").exists()


def test_scipy_least_squares_over_simulate_reproduces_the_fit(root):
    # python/examples/least_squares.py: the crate's residuals written in Python over
    # atiim.simulate, solved by SciPy; the estimate equals atiim fit's to 1e-6
    # (the crate's fit stops at its own tolerances, ~1e-7 from the optimum here).
    sys.path.insert(0, os.path.join(root, "python", "examples"))
    import least_squares

    est = least_squares.fit_tire("B")
    with open(os.path.join(root, "reports", "outdoor", "fit.json"), encoding="utf-8") as fh:
        shipped = json.load(fh)["tires"]["B"]["params"]
    for name, value in est.items():
        assert math.isclose(value, shipped[name]["value"], rel_tol=1e-6), (name, value)


def test_run_and_validate_in_process(root):
    assert atiim.run(["validate", os.path.join(root, "experiments", "outdoor.toml")]) is True
    with pytest.raises(atiim.AtiimError, match="unrecognized subcommand"):
        atiim.run(["no-such-command"])


def test_frames_fall_back_to_dicts_of_arrays():
    atiim.set_frames("dict")
    try:
        assert atiim.frames_backend() == "dict"
    finally:
        atiim.set_frames(None)
    with pytest.raises(atiim.AtiimError):
        atiim.set_frames("excel")


def test_a_changed_compounds_file_is_read_again_whatever_its_time(root, tmp_path):
    # The module cached compounds.toml by modification time: content written under
    # the old time (`cp -p`, `tar x`, `rsync -t`, coarse clocks) returned the old
    # compound's μ (issue 31). Keyed by content, a new E gives the new μ — the same
    # as a fresh read of a file of another name.
    src = open(os.path.join(root, COMPOUNDS)).read()
    path = tmp_path / "compounds.toml"
    path.write_text(src)
    stamp = os.stat(path).st_mtime_ns
    m = atiim.read_map(os.path.join(root, MAP))
    args = dict(tire="B", speed=0.06, slip=-0.1, ice_temp=-1.0, f=2.6e-3, d=7.5e-3)
    old = atiim.simulate(m, compounds=str(path), **args).record["mu_total"]
    stiffer = src.replace("youngs_modulus_Pa = 3.3783e6", "youngs_modulus_Pa = 6.7566e6", 1)
    assert stiffer != src
    path.write_text(stiffer)
    os.utime(path, ns=(stamp, stamp))
    assert os.stat(path).st_mtime_ns == stamp
    new = atiim.simulate(m, compounds=str(path), **args).record["mu_total"]
    fresh_path = tmp_path / "fresh.toml"
    fresh_path.write_text(stiffer)
    fresh = atiim.simulate(m, compounds=str(fresh_path), **args).record["mu_total"]
    assert new == fresh, (old, new, fresh)
    # E doubled changes μ_total by far more than rounding (the E sensitivity is ~1:3)
    assert abs(new - old) > 1e-3 * abs(old), (old, new)
