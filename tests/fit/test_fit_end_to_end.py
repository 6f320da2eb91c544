"""End to end: smoke MD artefacts -> `mdsph fit` -> a card that `mdsph simulate` accepts.

The smoke MD artefacts come from the real MD smoke chain when the MD stage commands and
their smoke configs exist (test marked slow); the always-run test uses synthetic smoke
artefacts written in exactly the docs/artefacts.md layout (results.smoke = true).
"""
import json
from pathlib import Path

import pytest

from fit_helpers import ROOT, card, make_inputs, run_mdsph
from support.synthetic_md import Synthetic
from test_fit_cards_simulate import run_simulate_with_card

STAGES = ("equilibrate", "tensile", "bulk", "conductivity", "expansion")


def _fit_then_simulate(cfg: Path, tmp_path: Path, *extra) -> dict:
    out = tmp_path / "fit"
    r = run_mdsph("fit", cfg, "--out", out, "--quiet", *extra)
    assert r.returncode == 0, r.stderr + r.stdout
    c = card(out)
    assert "smoke" in c["flags"], "cards made from smoke MD runs say so"
    assert json.loads((out / "summary.json").read_text())["results"]["smoke"] is True
    run_simulate_with_card(tmp_path, out / "card.json")
    return c


def test_synthetic_smoke_artefacts_fit_into_a_card_simulate_accepts(tmp_path):
    # smoke-like: few seeds, short series, noisier
    syn = Synthetic(seed=99, smoke=True, n_seeds=2, tensile_points=21, bulk_points=21,
                    stress_noise=40e6, pressure_noise=40e6, trace_points=60, endpoint_points=1)
    _, cfg = make_inputs(tmp_path, syn)
    c = _fit_then_simulate(cfg, tmp_path)
    assert c["stress_strain"]["n_seeds"] == 2


def _md_smoke_configs() -> dict | None:
    try:
        from cli.main import app
    except Exception:   # pragma: no cover
        return None
    names = {c.name or c.callback.__name__ for c in app.registered_commands}
    if not set(STAGES) <= names:
        return None
    found = {}
    md = ROOT / "configs" / "md"
    for s in STAGES:
        cands = sorted(p for p in md.rglob("*.yaml") if "smoke" in str(p.relative_to(md)) and s in p.name)
        if not cands:
            return None
        found[s] = cands[0]
    return found


@pytest.mark.slow
def test_md_smoke_chain_fits_into_a_card_simulate_accepts(tmp_path):
    cfgs = _md_smoke_configs()
    assert cfgs is not None, "every MD stage needs a smoke config (configs/md/*smoke*.yaml) and a command"
    overrides = []
    for s in STAGES:   # the MD stages chain through their default out dirs runs/<stage>/<name>
        r = run_mdsph(s, cfgs[s], "--force", "--quiet", timeout=1800)
        assert r.returncode == 0, f"mdsph {s} {cfgs[s]}:\n{r.stderr}"
        overrides += ["--set", f"inputs.{s}={ROOT / 'runs' / s / cfgs[s].stem}"]
    _fit_then_simulate(ROOT / "configs" / "fit" / "smoke.yaml", tmp_path, *overrides)
