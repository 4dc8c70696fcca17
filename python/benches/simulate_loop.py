"""10 000 `atiim.simulate` calls on the shipped map at the rig (0.06 m/s, 10 %
braking, tire B, f = 2.6e-3, d = 7.5e-3; the averages only), timed per call.

Compare with the crate's own per-call time for the same work, the criterion bench
`simulate_run_shipped_map_rig` (cargo bench --bench forward -- simulate_run): the
module adds its per-call overhead (argument conversion, the map copied into the
crate, the record turned into a dict) and nothing else. Run from the repository's
root:  python python/benches/simulate_loop.py [N]
"""

import os
import sys
import time

import atiim

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def main(n: int = 10_000) -> None:
    m = atiim.read_map(os.path.join(ROOT, "datasets", "maps", "synthetic-4kN-144kPa-s010.csv"))
    compounds = os.path.join(ROOT, "datasets", "materials", "compounds.toml")
    kw = dict(compounds=compounds, tire="B", speed=0.06, slip=-0.1, ice_temp=-1.0, f=2.6e-3, d=7.5e-3, fields=False)
    atiim.simulate(m, **kw)  # warm: the compounds file is read once and cached
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        for _ in range(n):
            atiim.simulate(m, **kw)
        best = min(best, (time.perf_counter() - t) / n)
    t = time.perf_counter()
    for _ in range(n):
        atiim.simulate(m, fields=True, **{k: v for k, v in kw.items() if k != "fields"})
    with_fields = (time.perf_counter() - t) / n
    print(f"atiim.simulate, {n} calls, best of 3: {best * 1e6:.1f} µs per call (averages only)")
    print(f"atiim.simulate with the cell fields as arrays: {with_fields * 1e6:.1f} µs per call")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 10_000)
