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


def _interrupted_at_half_a_second(script):
    """Runs `script` in a fresh Python, sends SIGINT 0.5 s after it prints "ready",
    and returns the lines it printed after (it must exit 0)."""
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "ready"
    time.sleep(0.5)
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=120)
    assert p.returncode == 0, out
    return out.strip().splitlines()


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
    lines = _interrupted_at_half_a_second(script)
    # the fit on one thread takes several seconds: SIGINT at 0.5 s stops it
    assert lines[0].startswith("interrupted"), lines
    assert lines[-1] == "after True", lines


def test_a_thread_count_out_of_bounds_is_refused_at_once(root, atiim_bin):
    # threads = 10**6 started threads one by one and hung (issue 31): refused
    # before any work, as the CLI refuses RAYON_NUM_THREADS above 1024
    exp = os.path.join(root, "experiments", "outdoor.toml")
    for n in (0, 10**6):
        start = time.monotonic()
        try:
            atiim.fit(exp, threads=n)
        except atiim.AtiimError as e:
            assert f"threads = {n}: give 1 to 1024 threads" in str(e), str(e)
        else:
            raise AssertionError(f"threads = {n} was accepted")
        assert time.monotonic() - start < 1.0
    cli = subprocess.run(
        [atiim_bin, "validate", exp],
        env={**os.environ, "RAYON_NUM_THREADS": "1000000"},
        capture_output=True,
        text=True,
    )
    assert cli.returncode == 1, cli.stderr
    assert "RAYON_NUM_THREADS = 1000000: give 1 to 1024 threads" in cli.stderr


def test_a_fit_may_not_write_another_reports_folder(root, tmp_path):
    # atiim.fit(exp, out="reports/rig-table3-plane") overwrote that report's
    # fit.json, and out="reports/" was accepted (issue 31): the module refuses both,
    # as the CLI does, before any work, and the folder keeps its files
    exp = os.path.join(root, "experiments", "outdoor.toml")
    other = os.path.join(root, "reports", "rig-table3-plane")
    before = open(os.path.join(other, "fit.json"), "rb").read()
    for out, want in (
        (other, "is also the folder of rig-table3-plane (fit,"),
        (os.path.join(root, "reports"), "is the project's reports folder"),
    ):
        start = time.monotonic()
        try:
            atiim.fit(exp, out=out)
        except atiim.AtiimError as e:
            assert want in str(e), str(e)
        else:
            raise AssertionError(f"out = {out} was accepted")
        assert time.monotonic() - start < 2.0
    assert open(os.path.join(other, "fit.json"), "rb").read() == before


def test_ctrl_c_in_the_main_thread_stops_a_fit_in_another_thread(root):
    # Python delivers SIGINT to its main thread only: a fit in a worker thread never
    # saw it and ran on while the main thread raised KeyboardInterrupt (issue 31).
    script = textwrap.dedent(
        f"""
        import sys, threading, time, atiim
        exp = {os.path.join(root, "experiments", "outdoor.toml")!r}
        out = {{}}
        def work():
            t = time.time()
            try:
                atiim.fit(exp, threads=1)
                out["worker"] = "finished"
            except KeyboardInterrupt:
                out["worker"] = "interrupted"
            out["seconds"] = time.time() - t
        w = threading.Thread(target=work)
        w.start()
        print("ready", flush=True)
        try:
            while w.is_alive():
                time.sleep(0.01)
        except KeyboardInterrupt:
            print("main interrupted", flush=True)
        w.join()
        print("worker", out["worker"], "%.2f" % out["seconds"], flush=True)
        r = atiim.fit(exp)
        print("after", r.converged, flush=True)
        """
    )
    lines = _interrupted_at_half_a_second(script)
    assert lines[0] == "main interrupted", lines
    # the fit on one thread takes several seconds: stopped within one iteration
    worker = lines[1].split()
    assert worker[:2] == ["worker", "interrupted"], lines
    assert float(worker[2]) < 3.0, lines
    # the request does not outlive the fits it stopped
    assert lines[-1] == "after True", lines
