"""``mdsph plan STAGE CONFIG``: LAMMPS inputs, batch job script and projected cost of an MD stage
(nothing is run; see mdprops.plan and docs/cluster.md)."""
from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from .app import SetOpt, app
from .stage import fail


@app.command()
def plan(stage: str = typer.Argument(..., help="equilibrate | tensile | bulk | conductivity | expansion"),
         config: Path = typer.Argument(..., help="the stage's YAML config"),
         set_: Optional[List[str]] = SetOpt,
         atoms: Optional[int] = typer.Option(None, "--atoms", help="atom count when the stage's input does not exist yet (full scale: 202752)"),
         inputs: bool = typer.Option(True, "--inputs/--no-inputs", help="print the generated LAMMPS inputs"),
         out: Optional[Path] = typer.Option(None, "--out", "-o", help="write the plan (markdown) to this file")):
    """Print the generated LAMMPS inputs, the batch job script and the projected cost (atom-steps,
    core-hours, wall time per job) of an MD stage, without running anything."""
    from mdsph.artefacts import atomic_write_text
    from mdsph.config import load_config
    from mdsph.errors import MdsphError
    from mdsph.stages import MD_STAGES
    from pipeline.registry import config_model

    if stage not in MD_STAGES:
        fail(f"plan: stage '{stage}' is not an MD stage; allowed: {', '.join(MD_STAGES)}")
    try:
        from mdprops.plan import plan_stage, render

        cfg, _ = load_config(config, config_model(stage), set_ or [])
        text = render(plan_stage(stage, cfg, atoms), show_inputs=inputs)
    except MdsphError as exc:
        fail(str(exc), exc.exit_code)
    if out is not None:
        atomic_write_text(out, text)
        typer.echo(f"wrote {out}")
    else:
        typer.echo(text, nl=False)
