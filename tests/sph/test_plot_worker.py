"""The figure worker (sphsolver/plot_worker.py): started early by the simulate runner, reused by
the driver while idle, figures complete on disk when finish() returns, errors re-raised.

Each check runs in a fresh interpreter: the worker is only forked while matplotlib is not yet
loaded in the process (else the figures are drawn in-process), and earlier tests load it."""
import subprocess
import sys
import textwrap

import pytest

HEAD = """
import sys
import numpy as np
from pathlib import Path
from sphsolver import plot_worker
assert "matplotlib" not in sys.modules
tmp = Path(sys.argv[1])
"""


def _run(body: str, tmp_path) -> str:
    r = subprocess.run([sys.executable, "-c", HEAD + textwrap.dedent(body), str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


def test_an_idle_worker_is_reused_and_its_figures_are_on_disk_after_finish(tmp_path):
    _run("""
        assert plot_worker.start()
        first = plot_worker._worker[0]
        assert plot_worker.start() and plot_worker._worker[0] is first    # the driver's start() keeps it
        s = np.linspace(0.0, 1.0, 11)
        path = tmp / "p.png"
        plot_worker.draw("probe_profiles", path, "t", "x [m]", s, [1.0], [s ** 2], None, "temperature")
        plot_worker.finish()
        assert path.stat().st_size > 1000 and plot_worker._worker is None
        assert not first.is_alive()
        assert "matplotlib" not in sys.modules                                # drawn in the worker
    """, tmp_path)


def test_a_worker_with_jobs_is_not_reused_by_a_new_run(tmp_path):
    """A worker that holds jobs belongs to a run that never called finish() (it failed): the next
    run's start() stops it and forks its own."""
    _run("""
        assert plot_worker.start()
        first = plot_worker._worker[0]
        plot_worker.draw("probe_profiles", tmp / "a.png", "t", "x", np.zeros(3), [0.0], [np.zeros(3)], None,
                         "temperature")
        assert plot_worker.start() and plot_worker._worker[0] is not first
        first.join(5)
        assert not first.is_alive()
        plot_worker.abandon()
    """, tmp_path)


def test_a_failed_figure_is_reported_by_finish(tmp_path):
    _run("""
        assert plot_worker.start()
        plot_worker.draw("probe_profiles", tmp / "no" / "dir" / "p.png", "t", "x", np.zeros(3), [0.0],
                         ["not an array of the right length"], None, "temperature")
        try:
            plot_worker.finish()
        except RuntimeError as exc:
            assert "figures failed: probe_profiles" in str(exc), exc
        else:
            raise AssertionError("finish() did not report the failed figure")
    """, tmp_path)


@pytest.mark.parametrize("value", ["off", "0"])
def test_the_worker_can_be_turned_off(tmp_path, monkeypatch, value):
    monkeypatch.setenv("MDSPH_PLOT_WORKER", value)
    _run("""
        assert not plot_worker.start()
        s = np.linspace(0.0, 1.0, 5)
        plot_worker.draw("probe_profiles", tmp / "q.png", "t", "x", s, [1.0], [s], None, "temperature")
        assert (tmp / "q.png").stat().st_size > 1000 and "matplotlib" in sys.modules   # drawn here
    """, tmp_path)


def test_a_burst_of_figures_is_split_with_a_helper_and_its_errors_come_back(tmp_path):
    """Figures sent together are drawn by the worker and a forked helper (half each, on two
    cores); every good figure is on disk after finish(), and a figure that fails in the helper's
    half is reported like one that fails in the worker's."""
    _run("""
        assert plot_worker.start()
        s = np.linspace(0.0, 1.0, 11)
        good = [tmp / f"p{i}.png" for i in range(3)]
        for p in good[:2]:
            plot_worker.draw("probe_profiles", p, "t", "x [m]", s, [1.0], [s ** 2], None, "temperature")
        plot_worker.draw("probe_profiles", good[2], "t", "x [m]", s, [1.0], [s ** 2], None, "temperature")
        plot_worker.draw("probe_profiles", tmp / "no" / "dir" / "bad.png", "t", "x", np.zeros(3), [0.0],
                         ["not an array of the right length"], None, "temperature")   # last: the helper's half
        try:
            plot_worker.finish()
        except RuntimeError as exc:
            assert "figures failed: probe_profiles" in str(exc), exc
        else:
            raise AssertionError("finish() did not report the helper's failed figure")
        for p in good:
            assert p.stat().st_size > 1000, p
        assert "matplotlib" not in sys.modules
    """, tmp_path)
