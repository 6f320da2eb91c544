"""The figure worker (sphsolver/plot_worker.py): started early by the simulate runner, reused by
the driver while idle, figures complete on disk when finish() returns, errors re-raised."""
import sys

import numpy as np
import pytest

from sphsolver import plot_worker


@pytest.mark.skipif("matplotlib" in sys.modules, reason="matplotlib already loaded here: figures are drawn in-process")
def test_an_idle_worker_is_reused_and_its_figures_are_on_disk_after_finish(tmp_path):
    assert plot_worker.start()
    first = plot_worker._worker[0]
    assert plot_worker.start() and plot_worker._worker[0] is first      # the driver's start() keeps it
    s = np.linspace(0.0, 1.0, 11)
    path = tmp_path / "p.png"
    plot_worker.draw("probe_profiles", path, "t", "x [m]", s, [1.0], [s ** 2], None, "temperature")
    plot_worker.finish()
    assert path.stat().st_size > 1000 and plot_worker._worker is None
    assert not first.is_alive()


@pytest.mark.skipif("matplotlib" in sys.modules, reason="matplotlib already loaded here: figures are drawn in-process")
def test_a_worker_with_jobs_is_not_reused_by_a_new_run(tmp_path):
    """A worker that holds jobs belongs to a run that never called finish() (it failed): the next
    run's start() stops it and forks its own."""
    assert plot_worker.start()
    first = plot_worker._worker[0]
    plot_worker.draw("probe_profiles", tmp_path / "a.png", "t", "x", np.zeros(3), [0.0], [np.zeros(3)], None,
                     "temperature")
    assert plot_worker.start() and plot_worker._worker[0] is not first
    first.join(5)
    assert not first.is_alive()
    plot_worker.abandon()


@pytest.mark.skipif("matplotlib" in sys.modules, reason="matplotlib already loaded here: figures are drawn in-process")
def test_a_failed_figure_is_reported_by_finish(tmp_path):
    assert plot_worker.start()
    plot_worker.draw("probe_profiles", tmp_path / "no" / "dir" / "p.png", "t", "x", np.zeros(3), [0.0],
                     ["not an array of the right length"], None, "temperature")
    with pytest.raises(RuntimeError, match="figures failed: probe_profiles"):
        plot_worker.finish()
