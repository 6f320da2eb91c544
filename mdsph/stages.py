"""The one stage table: every ``mdsph`` stage, its config model, its runner and its summary schema.

This is data, not code: the config model and the runner are named by ``"module:attribute"``
strings (as entry points are), so this ground-floor module imports nothing above it. The
``pipeline`` package resolves the names (:func:`pipeline.registry.config_model`,
:func:`pipeline.registry.runner`); the CLI builds its commands from the table, ``study``
checks a sweep against the stage's model, ``fit`` names its inputs by the MD stages' schemas,
and ``mdsph config-reference`` documents every model in table order.

Every runner has one signature::

    runner(cfg, resolved, out_dir, config_path, quiet, *, force=False, resume=True) -> payload

and returns ``{"results": ..., "files": [...], "inputs": [...]}`` (``cli.stage.run_stage``
writes ``summary.json`` with ``schema = summary_schema``). To add a stage: write its config model
and runner in the package it belongs to, add one :class:`StageSpec` here, and (if it needs
options beyond the common ones) one command in ``cli/``; docs/architecture.md walks through it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Family = Literal["md", "fit", "solver", "reference", "report", "study"]


@dataclass(frozen=True)
class StageSpec:
    name: str                 #: the CLI sub-command and the default output folder runs/<name>/
    family: Family            #: md: LAMMPS stages; solver: simulate; reference: fdm; ...
    config_model: str         #: "module:Class" of the pydantic config model
    runner: str               #: "module:function" with the common runner signature
    title: str                #: heading in docs/config-reference.md
    help: str                 #: one line for ``mdsph --help``
    config_hint: str          #: what the CONFIG argument is

    @property
    def summary_schema(self) -> str:
        """The ``schema`` of the stage's summary.json."""
        return f"mdsph.{self.name.replace('-', '_')}"


_R = "pipeline.runners"

STAGES: tuple[StageSpec, ...] = (
    StageSpec("simulate", "solver", "sphsolver.scene:Scene", f"{_R}:run_simulate", "simulate: scene file",
              "Run an SPH scene: particles, physics, time control, probes -> H5MD, VTU + PVD, plots.",
              "scene YAML (see docs/config-reference.md)"),
    StageSpec("equilibrate", "md", "mdprops.stages.equilibrate:EquilibrateConfig", f"{_R}:run_equilibrate",
              "equilibrate: MD stage config",
              "Build the structure, CG-minimise, run the NVT/NPT segments -> final.data/.restart, density trace.",
              "equilibrate YAML (configs/md/equilibrate_*.yaml)"),
    StageSpec("tensile", "md", "mdprops.stages.tensile:TensileConfig", f"{_R}:run_tensile",
              "tensile: MD stage config",
              "Uniaxial x deformation at a constant engineering strain rate, N seeds -> sigma_xx(eps).",
              "tensile YAML (reads an equilibrate output dir)"),
    StageSpec("bulk", "md", "mdprops.stages.bulk:BulkConfig", f"{_R}:run_bulk", "bulk: MD stage config",
              "Triaxial deformation to +2.5% volume, N seeds -> hydrostatic pressure vs dV/V.",
              "bulk YAML (reads an equilibrate output dir)"),
    StageSpec("conductivity", "md", "mdprops.stages.conductivity:ConductivityConfig", f"{_R}:run_conductivity",
              "conductivity: MD stage config",
              "Muller-Plathe rNEMD along z -> temperature profile, exchanged energy, kappa.",
              "conductivity YAML (reads an equilibrate output dir)"),
    StageSpec("expansion", "md", "mdprops.stages.expansion:ExpansionConfig", f"{_R}:run_expansion",
              "expansion: MD stage config", "NPT at T0, then each target temperature -> box length vs T.",
              "expansion YAML (reads an equilibrate output dir)"),
    StageSpec("fit", "fit", "mdprops.fit.config:FitConfig", "mdprops.fit.stage:run_fit", "fit",
              "Fit the MD artefacts into a material card that `simulate` reads (materials.NAME.card).",
              "fit YAML (configs/fit/*.yaml, docs/fit.md)"),
    StageSpec("fdm", "reference", "sphsolver.fdm_config:FDMConfig", "sphsolver.fdm_stage:run_fdm",
              "fdm: 1D layered-bar reference",
              "1D finite-difference reference: layered bar, held end temperatures, harmonic interfaces.",
              "FDM YAML (configs/fdm/*.yaml, docs/fdm.md)"),
    StageSpec("insulation-report", "report", "sphsolver.insulation_report:InsulationReportConfig",
              f"{_R}:run_insulation_report", "insulation-report",
              "The paper's insulation study (its Sec 5): bare vs insulated aluminium plate against the FDM references.",
              "report YAML: the four run dirs (see configs/reports/)"),
    StageSpec("card-uncertainty", "report", "sphsolver.card_uncertainty:CardUncertaintyConfig",
              "sphsolver.card_uncertainty:run_card_uncertainty", "card-uncertainty",
              "A material card's uncertainties carried to the insulation study's headline results (FDM bar).",
              "report YAML: the FDM bar, the layer and the cards (configs/reports/card_uncertainty.yaml)"),
    StageSpec("study", "study", "pipeline.study:StudyConfig", f"{_R}:run_study_stage", "study: sweep file",
              "Sweep --set keys of a stage and tabulate chosen summary outputs against cost.",
              "study YAML (configs/studies/*.yaml, docs/speed-accuracy.md)"),
)

_BY_NAME = {s.name: s for s in STAGES}


def stage(name: str) -> StageSpec:
    """The spec of a stage; KeyError names the allowed stages."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f"unknown stage '{name}' (allowed: {', '.join(_BY_NAME)})") from None


def names(*families: Family) -> tuple[str, ...]:
    """Stage names in table order, optionally of some families only."""
    return tuple(s.name for s in STAGES if not families or s.family in families)


#: the MD stages, in pipeline order (fit reads one artefact of each)
MD_STAGES: tuple[str, ...] = names("md")
#: stages a study can drive (everything that takes CONFIG --set --out, except a study itself)
STUDY_STAGES: tuple[str, ...] = tuple(n for n in names() if n != "study")
