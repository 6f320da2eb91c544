"""The operator cache is opt-in (nothing written outside --out unless MDSPH_CACHE_DIR is set), and
an operator read back from it is the one a fresh build gives."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from mdsph.config import validate
from sphsolver import operator_cache
from sphsolver.particles import build_particles
from sphsolver.scene import Scene

ROOT = Path(__file__).resolve().parents[2]


def _ps():
    path = ROOT / "configs" / "sph" / "plate2d_heat.yaml"
    data = yaml.safe_load(path.read_text())
    data["resolution"]["dx"] = 0.05
    data["resolution"].pop("h", None)
    data["resolution"]["h_over_dx"] = 1.8
    scene = validate(Scene, data, path)
    return scene, build_particles(scene, path)


def test_cache_is_off_unless_asked(monkeypatch):
    monkeypatch.delenv("MDSPH_CACHE_DIR", raising=False)
    assert operator_cache.cache_dir() is None
    monkeypatch.setenv("MDSPH_CACHE_DIR", "off")
    assert operator_cache.cache_dir() is None


def test_cached_operator_equals_a_fresh_build(tmp_path, monkeypatch):
    scene, ps = _ps()
    monkeypatch.delenv("MDSPH_CACHE_DIR", raising=False)
    fresh, lim0, _ = operator_cache.thermal_operator_with_limit(ps, scene.heat_sources, "conservative")
    monkeypatch.setenv("MDSPH_CACHE_DIR", str(tmp_path))
    first, lim1, _ = operator_cache.thermal_operator_with_limit(ps, scene.heat_sources, "conservative")
    assert any(tmp_path.rglob("*.npz"))
    again, lim2, _ = operator_cache.thermal_operator_with_limit(ps, scene.heat_sources, "conservative")
    assert lim0 == lim1 == lim2
    for name in ("a", "nbr", "cnt", "src", "fixed", "heat_capacity", "volume", "held_rows"):
        for op in (first, again):
            assert np.array_equal(getattr(fresh, name), getattr(op, name)), name
    assert again.consistency_residual == fresh.consistency_residual
    # another scheme is another key: not served from the conservative entry
    paper, _, _ = operator_cache.thermal_operator_with_limit(ps, scene.heat_sources, "paper")
    assert paper.laplacian == "paper" and not np.array_equal(paper.a, fresh.a)
