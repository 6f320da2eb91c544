"""One sub-command per stage of the stage table (``mdsph.stages``): ``mdsph STAGE CONFIG.yaml
[--out DIR] [--set dotted.key=value ...] [--quiet] [--force]``. ``simulate`` adds
``--resume/--no-resume``; ``study`` resumes in place and ``--force`` reruns its points."""
from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from mdsph.stages import STAGES, StageSpec

from .app import ForceOpt, OutOpt, QuietOpt, SetOpt, app
from .stage import run_stage

#: more help for some stages (the full key reference is docs/config-reference.md)
_DETAILS = {
    "simulate": "Scene keys (all SI): name, dimension, resolution, materials, bodies, temperature_boundaries, "
                "heat_sources, physics, time, probes, numerics, analysis.",
    "fit": "Writes card.json, data.h5, plots/*.png, summary.json (docs/fit.md).",
    "fdm": "Writes data.h5 (/x, /time, /temperature, /material_id, ...), plots/temperature.png, summary.json.",
    "insulation-report": "Markdown + PNGs: midline temperatures, field maps, the paper's stated checks.",
    "study": "Keys: name, description, stage, config (relative to the study file), fixed, sweep, mode "
             "(grid | zip), linked, metrics (dotted paths into each point's summary.json; 'max:', 'min:', "
             "'mean:', 'last:' with '*' aggregate a list), cost (default wall_time_s), workers, timeout_s, "
             "plots. Points run into OUT/points/NNN; re-running resumes.",
}


def run_named_stage(spec: StageSpec, config: Path, out, set_, quiet: bool, force: bool, resume: bool = True):
    from pipeline import registry

    model, fn = registry.config_model(spec), registry.runner(spec)

    def runner(cfg, resolved, out_dir, config_path, quiet_):
        return fn(cfg, resolved, out_dir, config_path, quiet_, force=force, resume=resume)

    name = spec.summary_schema.removeprefix("mdsph.")  # summary schema and default runs/<name>/
    if spec.family == "study":   # a study resumes in place; its --force reruns the points
        return run_stage(name, config, model, runner, out=out, overrides=set_ or [], quiet=quiet,
                         force=True, resume=True)
    return run_stage(name, config, model, runner, out=out, overrides=set_ or [], quiet=quiet, force=force)


def _doc(spec: StageSpec) -> str:
    extra = _DETAILS.get(spec.name)
    return spec.help + (f"\n\n{extra}" if extra else "") + "\n\nFull key reference: docs/config-reference.md."


def _command(spec: StageSpec):
    hint = typer.Argument(..., help=spec.config_hint)
    if spec.name == "simulate":
        def command(config: Path = hint, out: Optional[Path] = OutOpt, set_: Optional[List[str]] = SetOpt,
                    quiet: bool = QuietOpt, force: bool = ForceOpt,
                    resume: bool = typer.Option(True, "--resume/--no-resume",
                                                help="continue from checkpoint.h5 in --out if one is there (default)")):
            run_named_stage(spec, config, out, set_, quiet, force, resume)
    elif spec.family == "study":
        def command(config: Path = hint, out: Optional[Path] = OutOpt, set_: Optional[List[str]] = SetOpt,
                    quiet: bool = QuietOpt,
                    force: bool = typer.Option(False, "--force", help="rerun every point, even finished ones")):
            run_named_stage(spec, config, out, set_, quiet, force)
    else:
        def command(config: Path = hint, out: Optional[Path] = OutOpt, set_: Optional[List[str]] = SetOpt,
                    quiet: bool = QuietOpt, force: bool = ForceOpt):
            run_named_stage(spec, config, out, set_, quiet, force)
    command.__name__ = spec.name.replace("-", "_")
    command.__doc__ = _doc(spec)
    return command


for _spec in STAGES:
    app.command(_spec.name, rich_help_panel="Stages")(_command(_spec))
