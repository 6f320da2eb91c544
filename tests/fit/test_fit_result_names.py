"""Unit-suffixed results keys (issue 17): the MD and fit summaries name a dimensional number
with its SI unit (``kappa_W_mK``, ``density_mean_kg_m3``, ``reference_temperature_K``, ...;
``mdsph.artefacts.RESULT_RENAMES``). Artefacts of the earlier schema versions (old names, as
the committed docs/results/md summaries have) still read: ``read_artefact`` maps their old
names, and ``fit`` makes the same card from them."""
import json
from pathlib import Path

import pytest

from fit_helpers import ROOT, card, make_inputs, run_mdsph
from mdsph.artefacts import RESULT_RENAMES, SCHEMA_VERSIONS, read_artefact, upgrade_results
from support.synthetic_md import Synthetic

SEED = 777


def test_old_and_new_names_give_the_same_card(tmp_path):
    cards, summaries = {}, {}
    for legacy in (False, True):
        root = tmp_path / ("legacy" if legacy else "current")
        dirs, cfg = make_inputs(root, Synthetic(seed=SEED, unit_suffixes=not legacy))
        co = json.loads((dirs["conductivity"] / "summary.json").read_text())
        assert ("kappa" in co["results"]) == legacy and ("kappa_W_mK" in co["results"]) != legacy
        assert co["schema_version"] == (2 if legacy else SCHEMA_VERSIONS["mdsph.conductivity"])
        r = run_mdsph("fit", cfg, "--out", root / "out", "--quiet")
        assert r.returncode == 0, r.stderr + r.stdout
        c = card(root / "out")
        cards[legacy] = {k: (v["value"], v["uncertainty"]) for k, v in c["properties"].items()}
        summaries[legacy] = json.loads((root / "out" / "summary.json").read_text())["results"]
    assert cards[True] == cards[False]
    res = summaries[False]
    for key in ("density_kg_m3", "conductivity_W_mK", "youngs_modulus_Pa", "bulk_modulus_Pa",
                "thermal_expansion_per_K", "specific_heat_J_kgK", "poisson_ratio", "alpha_temperature_K",
                "conductivity_uncertainty_W_mK", "stress_strain_Pa"):
        assert key in res, key
    assert "density" not in res and "conductivity" not in res
    assert res["conductivity_W_mK"] == cards[False]["conductivity"][0]


def test_read_artefact_maps_the_old_names_of_a_committed_summary():
    path = ROOT / "docs" / "results" / "md" / "dense_2x2x2_cycle2" / "summary.json"
    raw = json.loads(path.read_text())
    assert raw["schema_version"] == 1 and "density_mean" in raw["results"]
    res = read_artefact(path, "mdsph.equilibrate")["results"]
    assert res["density_mean_kg_m3"] == raw["results"]["density_mean"]
    assert res["pressure_mean_Pa"] == raw["results"]["pressure_mean"]
    assert "density_mean" not in res and res["n_atoms"] == raw["results"]["n_atoms"]


@pytest.mark.parametrize("schema", sorted(RESULT_RENAMES))
def test_rename_table_is_consistent(schema):
    since, names = RESULT_RENAMES[schema]
    assert SCHEMA_VERSIONS[schema] >= since
    assert len(set(names.values())) == len(names) and not set(names) & set(names.values())
    old = {k: i for i, k in enumerate(names)}
    assert upgrade_results(schema, since - 1, old) == {names[k]: i for k, i in old.items()}
    assert upgrade_results(schema, since, old) == old               # a current artefact: unchanged


def test_rename_table_is_documented():
    doc = (ROOT / "docs" / "artefacts.md").read_text()
    for schema, (since, names) in RESULT_RENAMES.items():
        for o, n in names.items():
            assert f"`{o}` -> `{n}`" in doc, (schema, o)
