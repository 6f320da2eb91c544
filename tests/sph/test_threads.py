"""The threads' wait policy (sphsolver/_threads.py): spin only on free cores, never override
the user's choice, never leak the SPH spin into LAMMPS subprocesses."""
import pytest

from sphsolver import _threads


@pytest.fixture
def clean_env(monkeypatch):
    for k in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT", "KMP_BLOCKTIME", "MDSPH_WAIT_POLICY"):
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setenv("NUMBA_NUM_THREADS", "2")
    return monkeypatch


def test_auto_spins_on_free_cores_and_sleeps_on_busy_ones(clean_env):
    clean_env.setattr(_threads, "_others_busy", lambda threads: False)
    assert _threads._choose_wait_policy() == "spin"
    import os
    assert os.environ["GOMP_SPINCOUNT"] == _threads.SPIN_COUNT and "OMP_WAIT_POLICY" not in os.environ
    clean_env.delenv("GOMP_SPINCOUNT")
    clean_env.setattr(_threads, "_others_busy", lambda threads: True)
    assert _threads._choose_wait_policy() == "passive"
    assert os.environ["OMP_WAIT_POLICY"] == "passive" and "GOMP_SPINCOUNT" not in os.environ


def test_user_choice_wins(clean_env):
    import os
    clean_env.setenv("OMP_WAIT_POLICY", "active")
    clean_env.setattr(_threads, "_others_busy", lambda threads: True)
    assert _threads._choose_wait_policy() == "user"
    assert os.environ["OMP_WAIT_POLICY"] == "active" and "GOMP_SPINCOUNT" not in os.environ


def test_forced_modes_and_single_thread(clean_env):
    import os
    clean_env.setattr(_threads, "_others_busy", lambda threads: False)
    clean_env.setenv("MDSPH_WAIT_POLICY", "passive")
    assert _threads._choose_wait_policy() == "passive"
    clean_env.delenv("OMP_WAIT_POLICY")
    clean_env.setenv("MDSPH_WAIT_POLICY", "spin")
    clean_env.setattr(_threads, "_others_busy", lambda threads: True)
    assert _threads._choose_wait_policy() == "spin"
    clean_env.delenv("GOMP_SPINCOUNT")
    clean_env.setenv("MDSPH_WAIT_POLICY", "auto")
    clean_env.setenv("NUMBA_NUM_THREADS", "1")
    clean_env.setattr(_threads, "_others_busy", lambda threads: False)
    assert _threads._choose_wait_policy() == "passive"      # one thread: nothing to hand over
    assert os.environ["OMP_WAIT_POLICY"] == "passive"


def test_lammps_subprocess_does_not_inherit_the_spin(clean_env):
    from mdprops.lammps_env import subprocess_env
    clean_env.setenv("GOMP_SPINCOUNT", _threads.SPIN_COUNT)
    env = subprocess_env(2, "passive")
    assert "GOMP_SPINCOUNT" not in env and env["OMP_WAIT_POLICY"] == "PASSIVE"
