"""Type stubs of the compiled half of `atiim` (python/src/lib.rs). Use the
package's functions (`atiim.simulate`, `atiim.fit`, …): these are their engines."""

from typing import Any, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

class AtiimError(ValueError):
    """A refusal: `message` as the CLI prints it; `file`, `line`, `key` where the
    message names them, else None."""

    message: str
    file: Optional[str]
    line: Optional[int]
    key: Optional[str]

def _interrupt() -> None:
    """Ask every running calibration of the process to stop (the SIGINT handler calls it)."""
    ...

def read_map(path: str, frame: Optional[int] = None, leading_edge: str = "first_row") -> Dict[str, Any]:
    """{"pressure": (rows, cols) array in Pa, "dx": m, "dy": m, "load_N": N, "warnings": [str]}"""

def read_campaign(path: str) -> Dict[str, Any]:
    """{"name", "synthetic", "leading_edge", "compounds", "truth", "tests": {column: values}}"""

def simulate(
    pressure: npt.NDArray[np.float64],
    dx: float,
    dy: float,
    compounds: str,
    tire: str,
    speed: float,
    slip: float,
    ice_temp: float,
    tire_temp: Optional[float] = None,
    threshold_kpa: float = 0.0,
    params: Optional[str] = None,
    f: Optional[float] = None,
    d: Optional[float] = None,
    gradz: Optional[float] = None,
    l: Optional[float] = None,
    mu_s: Optional[float] = None,
    beta: Optional[float] = None,
    k_t: Optional[float] = None,
    f_rr: Optional[float] = None,
    thermal: str = "point-source",
    observation: str = "direct",
    weighting: str = "area",
    beta_effusivity: bool = False,
    film: str = "approx",
    fields: bool = False,
) -> Tuple[Dict[str, Any], Optional[Dict[str, np.ndarray]]]:
    """(the `simulate --json` record, the cell fields or None)"""

def fit(experiment: str, out: Optional[str] = None, threads: Optional[int] = None) -> Dict[str, Any]:
    """{"record": fit.json, "residuals": {column: values} (residuals.csv), "covariance": {tire: (names, matrix)}}"""

def run(args: List[str], threads: Optional[int] = None) -> bool:
    """One command line in-process: True for exit 0, False for exit 1 with a report."""
