"""atiim — the ATIIM2.0 tire–ice friction workbench, in a notebook.

A thin layer over the Rust crate that the ``atiim`` command line is built on: the
same model, the same fits, the same refusals, with no second implementation.

    >>> import atiim
    >>> m = atiim.read_map("datasets/maps/synthetic-4kN-144kPa-s010.csv")
    >>> s = atiim.simulate(m, compounds="datasets/materials/compounds.toml", tire="B",
    ...                    speed=0.06, slip=-0.1, ice_temp=-1, f=2.6e-3, d=7.5e-3)
    >>> s["mu_total"]                       # the averages of `atiim simulate --json`
    >>> s.fields["dT"]                      # every cell field, numpy, NaN off contact
    >>> r = atiim.fit("experiments/outdoor.toml")
    >>> r.params                            # a data frame: tire, name, value, stderr, …

Units: SI in and out (Pa, m, m/s, N, K for rises), temperatures of ice and tread in
°C, slip as a signed ratio (traction > 0, braking < 0), exactly as the files and
the command line take them.

Data frames are polars frames when polars is installed, else pandas frames when
pandas is, else dicts of numpy arrays (one per column); ``set_frames("dict")``
(or ``"pandas"``, ``"polars"``) chooses. The crate holds no Arrow data for these
results, so each frame is built once from the crate's own records (a copy).

Every refusal raises :class:`AtiimError` (a ``ValueError``) with the message the
command line prints and, where the message names them, ``file``, ``line`` and
``key``. Long calls (``fit``, ``posterior``, ``compare``, ``sensitivity``,
``predict``) release the GIL, take ``threads=`` (default: one per core) and stop
between solver iterations on Ctrl-C with ``KeyboardInterrupt`` — in whichever
thread they run (a Ctrl-C stops every running calibration of the process).
"""

from __future__ import annotations

import csv
import json
import os
import tempfile
from dataclasses import dataclass, field
from typing import Any, Dict, List, NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np

from . import _atiim
from ._atiim import AtiimError, __version__


def _install_sigint_handler() -> None:
    """Make Ctrl-C stop every running calibration, in any thread.

    Python runs signal handlers in its main thread only: a fit in a background
    thread never sees the signal, and a Ctrl-C in the main thread left it running.
    At import (in the main thread) the default handler is wrapped: it asks the
    crate to stop every calibration between iterations (each raises
    ``KeyboardInterrupt`` in its own thread), then raises ``KeyboardInterrupt`` as
    before. A handler of the user's own (anything but Python's default) is left
    alone.
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        return

    def handler(signum, frame):
        _atiim._interrupt()
        signal.default_int_handler(signum, frame)

    signal.signal(signal.SIGINT, handler)


_install_sigint_handler()

__all__ = [
    "AtiimError",
    "Map",
    "Simulation",
    "FitResult",
    "RunResult",
    "read_map",
    "read_campaign",
    "Campaign",
    "simulate",
    "fit",
    "posterior",
    "compare",
    "sensitivity",
    "predict",
    "run",
    "set_frames",
    "frames_backend",
    "__version__",
]

PathLike = Union[str, "os.PathLike[str]"]

# ---------------------------------------------------------------- data frames

_FRAMES: Optional[str] = None


def set_frames(kind: Optional[str]) -> None:
    """Choose what tables come back as: ``"polars"``, ``"pandas"``, ``"dict"``
    (a dict of numpy arrays), or ``None`` for the default (the first of polars,
    pandas that is installed, else dict)."""
    global _FRAMES
    if kind not in (None, "polars", "pandas", "dict"):
        raise AtiimError(f"set_frames({kind!r}): expected 'polars', 'pandas', 'dict' or None")
    if kind in ("polars", "pandas"):
        __import__(kind)
    _FRAMES = kind


def frames_backend() -> str:
    """The kind of table results come back as now (see :func:`set_frames`)."""
    if _FRAMES is not None:
        return _FRAMES
    for kind in ("polars", "pandas"):
        try:
            __import__(kind)
            return kind
        except ImportError:
            pass
    return "dict"


def _frame(columns: Dict[str, Any]):
    cols = {k: (v if isinstance(v, np.ndarray) else np.asarray(v)) for k, v in columns.items()}
    kind = frames_backend()
    if kind == "polars":
        import polars as pl

        return pl.DataFrame(cols)
    if kind == "pandas":
        import pandas as pd

        return pd.DataFrame(cols)
    return cols


def _nan(x: Optional[float]) -> float:
    return float("nan") if x is None else float(x)


# ---------------------------------------------------------------- maps and the model


class Map(NamedTuple):
    """A pressure map: ``pressure`` (rows along rolling × columns across, Pa, 0 off
    the contact), ``dx`` (m, along rolling), ``dy`` (m, across), ``load_N`` (Σ p·ΔA)
    and the export's ``warnings``."""

    pressure: np.ndarray
    dx: float
    dy: float
    load_N: float
    warnings: List[str]


def read_map(path: PathLike, frame: Optional[int] = None, leading_edge: str = "first_row") -> Map:
    """Read a Tekscan ASCII export as ``atiim simulate --map`` reads it.

    ``frame`` picks the frame labelled ``Frame K`` (default: the mean of all
    frames); ``leading_edge="last_row"`` flips a map whose last row leads.
    """
    d = _atiim.read_map(os.fspath(path), frame, leading_edge)
    return Map(d["pressure"], d["dx"], d["dy"], d["load_N"], list(d["warnings"]))


@dataclass
class Simulation:
    """One forward evaluation: ``record`` is the dict ``atiim simulate --json``
    prints (``record["mu_total"]``, ``record["dT_mean_C"]``, …; indexing the
    Simulation indexes it), ``fields`` the cell fields as (rows, cols) numpy
    arrays — ``pressure`` (Pa), ``dT`` (K), ``film_height`` (m), ``mu_visc``,
    ``contact``, ``wet`` (bool), ``regime`` (0 dry or off, 1–3) — or None."""

    record: Dict[str, Any]
    fields: Optional[Dict[str, np.ndarray]] = None

    def __getitem__(self, key: str) -> Any:
        return self.record[key]

    def to_dict(self) -> Dict[str, Any]:
        return dict(self.record)


def simulate(
    pressure: Union[Map, np.ndarray],
    dx: Optional[float] = None,
    dy: Optional[float] = None,
    *,
    compounds: PathLike,
    tire: str,
    speed: float,
    slip: float,
    ice_temp: float,
    tire_temp: Optional[float] = None,
    f: Optional[float] = None,
    d: Optional[float] = None,
    gradz: Optional[float] = None,
    l: Optional[float] = None,  # noqa: E741 (the paper's symbol)
    mu_s: Optional[float] = None,
    beta: Optional[float] = None,
    k_t: Optional[float] = None,
    f_rr: Optional[float] = None,
    params: Optional[PathLike] = None,
    threshold_kpa: float = 0.0,
    thermal: str = "point-source",
    observation: str = "direct",
    weighting: str = "area",
    beta_effusivity: bool = False,
    film: str = "approx",
    fields: bool = True,
) -> Simulation:
    """The ATIIM2.0 forward model on one pressure grid, as ``atiim simulate``.

    ``pressure`` is a :class:`Map` (its spacing is used) or a 2-D array in Pa with
    rows along rolling (row 0 at the leading edge) and ``dx`` (m, along rolling),
    ``dy`` (m, across; default ``dx``). ``compounds`` is a compounds.toml and
    ``tire`` a tire in it; ``speed`` V in m/s, ``slip`` the signed ratio,
    ``ice_temp`` and ``tire_temp`` in °C (tread default: the ice's).

    The inputs ``f`` (–), ``d`` (m), ``gradz`` (–), ``l`` (m), ``mu_s``, ``beta``,
    ``k_t`` (N/m³), ``f_rr`` come from the keyword, else ``params`` (a params.toml
    a fit wrote), else the compound's ``[roughness]``, else the default, as on the
    command line. ``thermal``, ``observation``, ``weighting``, ``beta_effusivity``
    and ``film`` choose the model variant (docs/model.md §10). ``fields=False``
    skips the cell fields (faster in a loop).
    """
    if isinstance(pressure, Map):
        grid = pressure.pressure
        dx = pressure.dx if dx is None else dx
        dy = pressure.dy if dy is None else dy
    else:
        grid = pressure
    if dx is None:
        raise AtiimError("simulate: give dx (m, along rolling) with a pressure array, or pass a Map")
    arr = np.ascontiguousarray(grid, dtype=np.float64)
    if arr.ndim != 2:
        raise AtiimError(f"simulate: pressure must be a 2-D array (rows × columns), not {arr.ndim}-D")
    rec, flds = _atiim.simulate(
        arr,
        float(dx),
        float(dx if dy is None else dy),
        os.fspath(compounds),
        tire,
        float(speed),
        float(slip),
        float(ice_temp),
        tire_temp=None if tire_temp is None else float(tire_temp),
        threshold_kpa=float(threshold_kpa),
        params=None if params is None else os.fspath(params),
        f=f,
        d=d,
        gradz=gradz,
        l=l,
        mu_s=mu_s,
        beta=beta,
        k_t=k_t,
        f_rr=f_rr,
        thermal=thermal,
        observation=observation,
        weighting=weighting,
        beta_effusivity=beta_effusivity,
        film=film,
        fields=fields,
    )
    return Simulation(rec, flds)


class Campaign(NamedTuple):
    """A campaign folder as a fit reads it: ``tests`` one row per test (SI, the slip
    in Eq. 30's sign, σ filled in where tests.csv leaves it blank, ``map`` the
    resolved path, ``line`` in tests.csv), ``truth`` the true inputs per tire of
    a synthetic campaign, ``compounds`` the resolved compounds.toml."""

    name: str
    synthetic: bool
    leading_edge: str
    compounds: str
    truth: Dict[str, Dict[str, float]]
    tests: Any


def read_campaign(path: PathLike) -> Campaign:
    """Read a campaign folder (campaign.toml, tests.csv, maps) as ``atiim fit``
    reads it; its problems raise :class:`AtiimError` as ``atiim validate`` words
    them."""
    d = _atiim.read_campaign(os.fspath(path))
    return Campaign(
        d["name"], d["synthetic"], d["leading_edge"], d["compounds"], d["truth"], _frame(d["tests"])
    )


# ---------------------------------------------------------------- fits


def _param_rows(tires: Dict[str, Any]) -> Dict[str, list]:
    cols: Dict[str, list] = {
        k: []
        for k in (
            "tire",
            "name",
            "value",
            "stderr",
            "ci95_low",
            "ci95_high",
            "profile_ci95_low",
            "profile_ci95_high",
            "unit",
            "vary",
            "identifiability",
            "at_bound",
            "truth",
        )
    }
    for tire, t in tires.items():
        for name, p in t["params"].items():
            ci = p.get("ci95") or [None, None]
            pci = p.get("profile_ci95") or [None, None]
            cols["tire"].append(tire)
            cols["name"].append(name)
            cols["value"].append(float(p["value"]))
            cols["stderr"].append(_nan(p.get("stderr")))
            cols["ci95_low"].append(_nan(ci[0]))
            cols["ci95_high"].append(_nan(ci[1]))
            cols["profile_ci95_low"].append(_nan(pci[0]))
            cols["profile_ci95_high"].append(_nan(pci[1]))
            cols["unit"].append(p.get("unit", ""))
            cols["vary"].append(bool(p.get("vary", False)))
            cols["identifiability"].append(p.get("identifiability", ""))
            cols["at_bound"].append(bool(p.get("at_bound") or False))
            cols["truth"].append(_nan(p.get("truth")))
    return cols


@dataclass
class FitResult:
    """A calibration, as ``atiim fit`` makes it.

    ``record`` is fit.json as a dict; ``params`` one row per tire and input
    (value and stderr in SI, the Wald and profile 95 % intervals, identifiability,
    the truth of a synthetic campaign); ``residuals`` one row per datum;
    ``covariance[tire]`` the free inputs' covariance (SI; their order in
    ``covariance_names[tire]``); ``status[tire]`` the solver's outcome
    (``converged`` is the only success); ``warnings`` every warning of the fit,
    including whether the model describes the data.
    """

    record: Dict[str, Any]
    params: Any
    residuals: Any
    covariance: Dict[str, np.ndarray]
    covariance_names: Dict[str, List[str]]
    status: Dict[str, str]
    warnings: List[str]
    out: Optional[str] = None

    @property
    def converged(self) -> bool:
        """Whether every tire's best start converged."""
        return all(s == "converged" for s in self.status.values())

    def value(self, tire: str, name: str) -> float:
        """The fitted (or held) value of one input of one tire, SI."""
        return float(self.record["tires"][tire]["params"][name]["value"])

    def to_dict(self) -> Dict[str, Any]:
        """fit.json as a dict."""
        return json.loads(json.dumps(self.record))

    def __repr__(self) -> str:
        tires = ", ".join(f"{t}: {s}" for t, s in self.status.items())
        return f"<atiim.FitResult {self.record.get('experiment')!r} ({tires})>"


def fit(experiment: PathLike, out: Optional[PathLike] = None, threads: Optional[int] = None) -> FitResult:
    """Calibrate an experiment (EXP.toml) as ``atiim fit`` does.

    With ``out`` the report folder is written too (as ``atiim fit --out``);
    without it nothing is written. ``threads`` sizes the thread pool (default: one
    per core). Raises :class:`AtiimError` for a bad experiment or campaign.
    """
    d = _atiim.fit(os.fspath(experiment), None if out is None else os.fspath(out), threads)
    record = d["record"]
    warnings: List[str] = list(record.get("campaign_warnings", []))
    for tire, t in record["tires"].items():
        warnings += [f"tire {tire}: {w}" for w in t.get("quality_warnings", [])]
        warnings += [f"tire {tire}: {w}" for w in t.get("warnings", [])]
    cov = {t: m for t, (names, m) in d["covariance"].items()}
    names = {t: list(names) for t, (names, m) in d["covariance"].items()}
    return FitResult(
        record=record,
        params=_frame(_param_rows(record["tires"])),
        residuals=_frame(d["residuals"]),
        covariance=cov,
        covariance_names=names,
        status={t: r["status"] for t, r in record["tires"].items()},
        warnings=warnings,
        out=None if out is None else os.fspath(out),
    )


# ---------------------------------------------------------------- the other commands


@dataclass
class RunResult:
    """What a command wrote: ``record`` its JSON record (posterior.json,
    compare.json, predict.json) as a dict where it writes one, ``tables`` each CSV
    table it wrote as a data frame (by file stem), ``out`` the folder, ``ok``
    whether it exited 0."""

    record: Optional[Dict[str, Any]]
    tables: Dict[str, Any]
    out: str
    ok: bool
    _tmp: Any = field(default=None, repr=False)

    def to_dict(self) -> Dict[str, Any]:
        return json.loads(json.dumps(self.record)) if self.record is not None else {}

    def __getitem__(self, key: str) -> Any:
        return self.tables[key]


def _read_csv(path: str) -> Dict[str, np.ndarray]:
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        return {}
    head, body = rows[0], rows[1:]
    cols: Dict[str, np.ndarray] = {}
    for i, name in enumerate(head):
        vals = [r[i] if i < len(r) else "" for r in body]
        try:
            cols[name] = np.array([float(v) if v != "" else float("nan") for v in vals])
        except ValueError:
            cols[name] = np.array(vals, dtype=object)
    return cols


def run(args: Sequence[str], threads: Optional[int] = None) -> bool:
    """Run one ``atiim`` command line in-process (``["validate", "x.toml"]``):
    True where it exits 0, False where it exits 1 with its report written; an
    error raises :class:`AtiimError` with the command's message."""
    return _atiim.run([os.fspath(a) for a in args], threads)


def _command(args: List[str], out: Optional[PathLike], record: Optional[str], threads: Optional[int]) -> RunResult:
    tmp = None
    if out is None:
        tmp = tempfile.TemporaryDirectory(prefix="atiim-")
        folder = tmp.name
    else:
        folder = os.fspath(out)
    ok = run(args + ["--out", folder], threads)
    rec = None
    if record is not None and os.path.exists(os.path.join(folder, record)):
        with open(os.path.join(folder, record), encoding="utf-8") as fh:
            rec = json.load(fh)
    tables = {}
    for name in sorted(os.listdir(folder)):
        if name.endswith(".csv"):
            tables[name[:-4]] = _frame(_read_csv(os.path.join(folder, name)))
    return RunResult(rec, tables, folder, ok, tmp)


def posterior(
    experiment: PathLike,
    out: Optional[PathLike] = None,
    seed: Optional[int] = None,
    until_ess: Optional[int] = None,
    threads: Optional[int] = None,
) -> RunResult:
    """Sample the posterior of the experiment's inputs as ``atiim posterior``:
    ``record`` is posterior.json (per tire: each input's median, quantiles, ESS,
    R̂; the sampler's diagnostics; whether the fit describes the data). Written
    to ``out``, or to a temporary folder that lives as long as the result."""
    args = ["posterior", os.fspath(experiment)]
    if seed is not None:
        args += ["--seed", str(int(seed))]
    if until_ess is not None:
        args += ["--until-ess", str(int(until_ess))]
    return _command(args, out, "posterior.json", threads)


def compare(experiments: Sequence[PathLike], out: Optional[PathLike] = None, threads: Optional[int] = None) -> RunResult:
    """Fit experiments on one campaign and score them per tire (AIC, AICc, BIC,
    cross-validation) as ``atiim compare``: ``record`` is compare.json."""
    if isinstance(experiments, (str, os.PathLike)):
        experiments = [experiments]
    return _command(["compare"] + [os.fspath(e) for e in experiments], out, "compare.json", threads)


def sensitivity(experiment: PathLike, out: Optional[PathLike] = None, threads: Optional[int] = None) -> RunResult:
    """The sensitivity studies of the experiment's ``[sensitivity]`` table as
    ``atiim sensitivity``: ``tables`` holds ``elasticities``, ``sobol``, ``morris``
    and ``curves`` (whichever the table asks for) as data frames."""
    return _command(["sensitivity", os.fspath(experiment)], out, None, threads)


def predict(
    experiment: PathLike,
    sweep: Optional[str] = None,
    out: Optional[PathLike] = None,
    threads: Optional[int] = None,
    **held: Any,
) -> RunResult:
    """The fitted model on a grid of one condition with a 95 % band, as ``atiim
    predict``: ``sweep="slip=-0.3:0.3:121"``; other conditions by keyword
    (``speed=``, ``load=``, ``ice_temp=``, ``tire=[…]``). ``tables["curves"]``
    holds the curves; ``record`` is predict.json."""
    args = ["predict", os.fspath(experiment)]
    if sweep is not None:
        args += ["--sweep", sweep]
    for k, v in held.items():
        flag = "--" + k.replace("_", "-")
        for item in v if isinstance(v, (list, tuple)) else [v]:
            args += [flag, str(item)]
    return _command(args, out, "predict.json", threads)
