"""The LAMMPS runs' OpenMP wait policy (mdprops.settings.choose_wait_policy): one thread sleeps,
several threads spin for a bounded while on free cores and sleep on busy ones, an explicit
choice is kept, and the engine hands the choice to the LAMMPS child's environment."""
import subprocess

import pytest

from mdprops import engine, settings
from mdprops.lammps_env import subprocess_env
from mdprops.settings import RunSettings, choose_wait_policy
from mdsph.cpu import SPIN_COUNT


@pytest.mark.parametrize("busy", [False, True])
def test_auto(monkeypatch, busy):
    monkeypatch.setattr(settings, "others_busy", lambda threads: busy)
    auto = RunSettings()
    assert auto.wait_policy == "auto"
    assert choose_wait_policy(auto, 1) == ("passive", None)
    assert choose_wait_policy(auto, 2) == (("passive", None) if busy else ("active", SPIN_COUNT))


def test_explicit_choice_is_kept(monkeypatch):
    monkeypatch.setattr(settings, "others_busy", lambda threads: False)
    assert choose_wait_policy(RunSettings(wait_policy="passive"), 2) == ("passive", None)
    monkeypatch.setattr(settings, "others_busy", lambda threads: True)
    assert choose_wait_policy(RunSettings(wait_policy="active"), 2) == ("active", None)


def test_environment(monkeypatch):
    monkeypatch.setenv("GOMP_SPINCOUNT", "123")       # e.g. left by the SPH solver's import
    env = subprocess_env(2, "active", SPIN_COUNT)
    assert env["OMP_WAIT_POLICY"] == "ACTIVE" and env["GOMP_SPINCOUNT"] == SPIN_COUNT
    assert env["OMP_NUM_THREADS"] == "2"
    env = subprocess_env(2, "passive")
    assert env["OMP_WAIT_POLICY"] == "PASSIVE" and "GOMP_SPINCOUNT" not in env


def test_engine_passes_the_policy_to_the_child(monkeypatch, tmp_path):
    seen = {}

    class FakeProc:
        returncode = 0

        def __init__(self, cmd, cwd=None, env=None, **kw):
            seen.update(env)

        def poll(self):
            return 0

        def wait(self, timeout=None):
            return 0

    monkeypatch.setattr(settings, "others_busy", lambda threads: False)
    monkeypatch.setattr(subprocess, "Popen", FakeProc)
    engine.run_input("print hello\n", tmp_path, "run", RunSettings(), 2)   # the fake child runs nothing
    assert seen["OMP_WAIT_POLICY"] == "ACTIVE" and seen["GOMP_SPINCOUNT"] == SPIN_COUNT
    seen.clear()
    engine.run_input("print hello\n", tmp_path, "run", RunSettings(), 1)
    assert seen["OMP_WAIT_POLICY"] == "PASSIVE" and "GOMP_SPINCOUNT" not in seen
