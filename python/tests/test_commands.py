"""posterior, compare and sensitivity from Python run the crate's commands
in-process: the same records and tables as the command line on the same inputs
(same seed: equal to 1e-12), written to a folder of the caller's or a temporary one."""

import json
import math
import os
import subprocess

import numpy as np
import pytest

import atiim
from test_module import assert_same

SMALL = os.path.join("python", "tests", "data", "outdoor-b-small.toml")


def cli(atiim_bin, root, args):
    subprocess.run([atiim_bin] + args, cwd=root, check=True, capture_output=True)


def test_posterior_equals_the_cli(root, atiim_bin, tmp_path):
    exp = os.path.join(root, SMALL)
    cli(atiim_bin, root, ["posterior", exp, "--out", str(tmp_path / "cli")])
    with open(tmp_path / "cli" / "posterior.json", encoding="utf-8") as fh:
        want = json.load(fh)
    r = atiim.posterior(exp)  # a temporary folder
    assert r.ok
    assert_same(r.record, want)
    # the record carries the sampler's verdict and the fit's warnings
    b = r.record["tires"]["B"]
    assert set(b["params"]) == {"f", "d"}
    assert b["params"]["d"]["q025"] < b["params"]["d"]["median"] < b["params"]["d"]["q975"]


def test_compare_equals_the_cli(root, atiim_bin, tmp_path):
    exps = [os.path.join(root, "experiments", e) for e in ("brush-brush.toml", "brush-direct.toml")]
    cli(atiim_bin, root, ["compare"] + exps + ["--out", str(tmp_path / "cli")])
    with open(tmp_path / "cli" / "compare.json", encoding="utf-8") as fh:
        want = json.load(fh)
    r = atiim.compare(exps, out=tmp_path / "py")
    assert r.ok and r.out == str(tmp_path / "py")
    assert_same(r.record, want)


def test_sensitivity_tables_equal_the_cli(root, atiim_bin, tmp_path):
    exp = os.path.join(root, SMALL)
    cli(atiim_bin, root, ["sensitivity", exp, "--out", str(tmp_path / "cli")])
    atiim.set_frames("dict")
    try:
        r = atiim.sensitivity(exp)
    finally:
        atiim.set_frames(None)
    assert {"sobol", "morris", "elasticities", "curves"} <= set(r.tables)
    for name, table in r.tables.items():
        want = atiim._read_csv(str(tmp_path / "cli" / f"{name}.csv"))
        assert table.keys() == want.keys(), name
        for col, v in table.items():
            if v.dtype == object:
                assert list(v) == list(want[col]), (name, col)
            else:
                np.testing.assert_allclose(v, want[col], rtol=1e-12, atol=0.0, equal_nan=True)
    # At these two tests the contact is dry at the truth, so f (which acts only
    # through the water film, docs/model.md §5) has no effect and E carries all of
    # μ_total's variance: S1(E) near 1, ST(f) near 0.
    s = r.tables["sobol"]
    rows = {(o, i): k for k, (o, i) in enumerate(zip(s["output"], s["input"]))}
    assert s["S1"][rows[("mu_total", "E")]] > 0.9
    assert abs(s["ST"][rows[("mu_total", "f")]]) < 0.01


def test_a_posterior_of_a_bad_experiment_raises(root, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(open(os.path.join(root, SMALL), encoding="utf-8").read().replace("steps = 200", "steps = -5"))
    with pytest.raises(atiim.AtiimError) as e:
        atiim.posterior(str(bad))
    assert e.value.file == str(bad)


def test_predict_equals_the_cli(root, atiim_bin, tmp_path):
    # the fitted model on a slip grid with its delta-method band, as `atiim predict`
    exp = os.path.join(root, "experiments", "rig-table3.toml")
    args = ["--sweep", "slip=-0.3:0.3:21", "--tire", "B"]
    cli(atiim_bin, root, ["predict", exp] + args + ["--out", str(tmp_path / "cli")])
    with open(tmp_path / "cli" / "predict.json", encoding="utf-8") as fh:
        want = json.load(fh)
    atiim.set_frames("dict")
    try:
        r = atiim.predict(exp, sweep="slip=-0.3:0.3:21", tire=["B"])
    finally:
        atiim.set_frames(None)
    assert r.ok
    assert_same(r.record, want)
    c = r.tables["curves"]
    assert len(c["slip"]) == 21
    # the band holds the prediction: lo ≤ μ ≤ hi at every grid point
    assert np.all(c["mu_lo95"] <= c["mu"]) and np.all(c["mu"] <= c["mu_hi95"])
