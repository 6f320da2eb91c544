"""The threads' wait policy (sphsolver/_threads.py): spin only on free cores, never override
the user's choice, never leak the SPH spin into LAMMPS subprocesses."""
import pytest

from sphsolver import _threads


@pytest.fixture
def clean_env(monkeypatch):
    for k in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT", "KMP_BLOCKTIME", "MDSPH_WAIT_POLICY"):
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setenv("NUMBA_NUM_THREADS", "2")
    monkeypatch.setattr(_threads, "_others_cores", lambda interval_s=0.05, since_import=False: 0.0)
    monkeypatch.setattr(_threads, "OTHERS_AT_START", _threads.OTHERS_AT_START)   # restored after the test
    return monkeypatch


def test_auto_spins_on_free_cores_and_sleeps_on_busy_ones(clean_env):
    clean_env.setattr(_threads, "_others_busy", lambda threads, used=None: False)
    assert _threads._choose_wait_policy() == "spin"
    import os
    assert os.environ["GOMP_SPINCOUNT"] == _threads.SPIN_COUNT and "OMP_WAIT_POLICY" not in os.environ
    clean_env.delenv("GOMP_SPINCOUNT")
    clean_env.setattr(_threads, "_others_busy", lambda threads, used=None: True)
    assert _threads._choose_wait_policy() == "passive"
    assert os.environ["OMP_WAIT_POLICY"] == "passive" and "GOMP_SPINCOUNT" not in os.environ


def test_user_choice_wins(clean_env):
    import os
    clean_env.setenv("OMP_WAIT_POLICY", "active")
    clean_env.setattr(_threads, "_others_busy", lambda threads, used=None: True)
    assert _threads._choose_wait_policy() == "user"
    assert os.environ["OMP_WAIT_POLICY"] == "active" and "GOMP_SPINCOUNT" not in os.environ


def test_forced_modes_and_single_thread(clean_env):
    import os
    clean_env.setattr(_threads, "_others_busy", lambda threads, used=None: False)
    clean_env.setenv("MDSPH_WAIT_POLICY", "passive")
    assert _threads._choose_wait_policy() == "passive"
    clean_env.delenv("OMP_WAIT_POLICY")
    clean_env.setenv("MDSPH_WAIT_POLICY", "spin")
    clean_env.setattr(_threads, "_others_busy", lambda threads, used=None: True)
    assert _threads._choose_wait_policy() == "spin"
    clean_env.delenv("GOMP_SPINCOUNT")
    clean_env.setenv("MDSPH_WAIT_POLICY", "auto")
    clean_env.setenv("NUMBA_NUM_THREADS", "1")
    clean_env.setattr(_threads, "_others_busy", lambda threads, used=None: False)
    assert _threads._choose_wait_policy() == "passive"      # one thread: nothing to hand over
    assert os.environ["OMP_WAIT_POLICY"] == "passive"


def test_lammps_subprocess_does_not_inherit_the_spin(clean_env):
    from mdprops.lammps_env import subprocess_env
    clean_env.setenv("GOMP_SPINCOUNT", _threads.SPIN_COUNT)
    env = subprocess_env(2, "passive")
    assert "GOMP_SPINCOUNT" not in env and env["OMP_WAIT_POLICY"] == "PASSIVE"


def test_the_adaptive_start_leaves_a_competitors_core_alone(monkeypatch):
    """Other work measured at the start: the run starts on the free cores (the operator build and
    the stability estimate ran on 2 threads against a competitor before the governor's first
    decision: +10 % whole-process, docs/benchmarks.md)."""
    monkeypatch.setattr(_threads.os, "cpu_count", lambda: 2)
    assert _threads.initial_threads(2, 0.0) == 2
    assert _threads.initial_threads(2, None) == 2            # not measured: as before
    assert _threads.initial_threads(2, 0.4) == 2             # under half a core: noise
    assert _threads.initial_threads(2, 0.9) == 1             # a CPU-bound competitor
    assert _threads.initial_threads(2, 1.8) == 1             # never below one
    assert _threads.initial_threads(1, 0.0) == 1


def test_a_governor_started_low_rises_when_the_cores_free_up(monkeypatch):
    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 numba threads")
    monkeypatch.setattr(_threads.os, "cpu_count", lambda: 2)
    samples = iter([(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)])       # machine busy time == ours: others idle
    monkeypatch.setattr(_threads.ThreadGovernor, "_read", staticmethod(lambda: next(samples)))
    g = _threads.ThreadGovernor(2, interval_s=0.0, current=1)
    assert g.current == 1 and g.enabled
    try:
        g._t_last -= 1.0
        assert g.update() == 2 and g.changes == 1
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
