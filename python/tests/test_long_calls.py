"""Long calls: the GIL is released while the crate works, `threads=` sizes the
pool without changing a number, and Ctrl-C stops a fit between iterations."""

import math
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import atiim


def test_fit_releases_the_gil_and_threads_change_no_number(root):
    exp = os.path.join(root, "experiments", "outdoor.toml")
    done = threading.Event()
    result = {}

    def work():
        result["fit"] = atiim.fit(exp, threads=1)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    ticks = 0
    while not done.is_set():
        ticks += 1  # runs only while the fit has let go of the GIL
        time.sleep(0.001)
    t.join()
    # a fit of ~2 s on one thread: the main thread ran throughout (a held GIL
    # would leave it at most a handful of ticks)
    assert ticks > 100, ticks
    one = result["fit"]
    many = atiim.fit(exp)  # rayon's default pool
    for tire in one.status:
        for name in ("f", "d", "gradz", "l"):
            assert one.value(tire, name) == many.value(tire, name), (tire, name)


def test_ctrl_c_interrupts_a_fit_and_the_next_fit_runs(root):
    script = textwrap.dedent(
        f"""
        import sys, time, atiim
        exp = {os.path.join(root, "experiments", "outdoor.toml")!r}
        print("ready", flush=True)
        t = time.time()
        try:
            atiim.fit(exp, threads=1)
            print("finished", flush=True)
        except KeyboardInterrupt:
            print("interrupted %.2f" % (time.time() - t), flush=True)
        r = atiim.fit(exp)
        print("after", r.converged, flush=True)
        """
    )
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "ready"
    time.sleep(0.5)
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=120)
    lines = out.strip().splitlines()
    # the fit on one thread takes several seconds: SIGINT at 0.5 s stops it
    assert lines[0].startswith("interrupted"), lines
    assert lines[-1] == "after True", lines
    assert p.returncode == 0
