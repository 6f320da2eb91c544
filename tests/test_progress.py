"""Progress people can read: simulated time, steps/s and an ETA at a fixed interval, also
when stderr is not a terminal (CI logs, batch); nothing with --quiet."""
import re
import time

import pytest

from conftest import CONFIGS, run_mdsph
from mdsph import progress


def _drive(monkeypatch, capsys, quiet=False, seconds=1.6):
    monkeypatch.setenv("MDSPH_PROGRESS_INTERVAL", "0.3")
    state = {"t": 0.0, "n": 0}
    with progress.progress_bar("job", total=10.0, unit="s", quiet=quiet,
                               poll=lambda: {"completed": state["t"], "step": state["n"]}):
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds:      # the caller never reports: the poll does
            time.sleep(0.05)
            state["t"] = time.monotonic() - t0      # 1 simulated s per wall s
            state["n"] = int(100 * state["t"])      # 100 steps per wall s
    return capsys.readouterr().err


def test_plain_lines_at_a_fixed_interval_with_time_rate_and_eta(monkeypatch, capsys):
    err = _drive(monkeypatch, capsys)
    lines = [ln for ln in err.splitlines() if ln.startswith("job:")]
    assert len(lines) >= 4, err                      # ~1.6 s / 0.3 s, plus the final line
    last_running = lines[-2]
    m = re.search(r"t = ([\d.e+-]+) s of 10 s\s+([\d.e+-]+) steps/s\s+elapsed \S+\s+ETA (\d+):(\d\d):(\d\d)",
                  last_running)
    assert m, last_running
    t, rate = float(m.group(1)), float(m.group(2))
    eta = int(m.group(3)) * 3600 + int(m.group(4)) * 60 + int(m.group(5))
    assert rate == pytest.approx(100, rel=0.3)
    assert eta == pytest.approx(10 - t, abs=1.5)     # remaining simulated time at 1 s/s


def test_quiet_prints_nothing(monkeypatch, capsys):
    assert _drive(monkeypatch, capsys, quiet=True, seconds=0.5) == ""


def test_coupled_run_without_a_terminal_prints_progress_lines(tmp_path):
    import os

    args = ("simulate", CONFIGS / "sph" / "plate2d_thermal_deformation.yaml", "--set", "resolution.dx=0.01",
            "--set", "time.end=0.2", "--set", "time.outputs=[0.1]", "--set", "output_vtu=false")
    # a fresh clone compiles the numba kernels in the first run: seconds at 0 % with no rate to
    # give an ETA from; warm the cache first so the lines below are those of a running solver
    assert run_mdsph(*args, "--out", tmp_path / "warm", "--quiet").returncode == 0
    env_before = os.environ.get("MDSPH_PROGRESS_INTERVAL")
    os.environ["MDSPH_PROGRESS_INTERVAL"] = "0.5"
    try:
        r = run_mdsph(*args, "--out", tmp_path / "o")
    finally:
        if env_before is None:
            del os.environ["MDSPH_PROGRESS_INTERVAL"]
        else:
            os.environ["MDSPH_PROGRESS_INTERVAL"] = env_before
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if "(TMC-SPH):" in ln]
    assert lines, r.stderr
    assert all(re.search(r"t = \S+ s of 0.2 s .*steps/s .*ETA \d+:\d\d:\d\d", ln) for ln in lines), lines
    assert "100.0%" in lines[-1]


def test_no_progress_inside_the_window_still_gives_a_rate_and_an_eta(monkeypatch):
    """A fast run's first samples can all carry the same state (the poll ran before any step
    was reported): the ETA falls back to the average since the start instead of '-:--:--'
    (found when a quiet machine ran the coupled test plate in 1 s)."""
    clock = {"t": 100.0}
    monkeypatch.setattr(progress.time, "monotonic", lambda: clock["t"])
    r = progress.Reporter("job", total=10.0, unit="s")
    clock["t"] = 102.0
    r.update(completed=5.0, step=50)
    r.update(completed=5.0, step=50)          # the same state again: no change inside the window
    rate, srate = r.rates()
    assert rate == pytest.approx(2.5) and srate == pytest.approx(25.0)   # 5 s and 50 steps in 2 s
    assert r.eta_s() == pytest.approx(2.0)
    assert "ETA 0:00:02" in r.detail() and "25 steps/s" in r.detail()
    clock["t"] = 103.0
    r.update(completed=7.0, step=70)          # real progress in the window wins again
    assert r.rates()[0] == pytest.approx(2.0)
