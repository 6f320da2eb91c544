"""``mdsph`` console script: one sub-command per pipeline stage.

Every stage: ``mdsph STAGE CONFIG.yaml [--out DIR] [--set dotted.key=value ...] [--quiet]``.
"""
from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from .stage import run_stage

def _exit_codes_epilog() -> str:
    from mdsph.errors import EXIT_CODES

    return "Exit codes: " + "; ".join(f"{k} {v}" for k, v in EXIT_CODES.items()) + "."


app = typer.Typer(add_completion=True, no_args_is_help=True, pretty_exceptions_show_locals=False,
                  rich_markup_mode=None, help="mdsph: MD-derived materials -> thermo-mechanically coupled SPH.",
                  epilog=_exit_codes_epilog())


def _version(value: bool):
    if value:
        from mdsph import code_version

        typer.echo(f"mdsph {code_version()}")
        raise typer.Exit(0)


@app.callback()
def _main(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="print the version (package + git commit) and exit"),
          print_config: bool = typer.Option(False, "--print-config",
                                            help="print the stage's resolved config (YAML, after --set, defaults "
                                                 "filled in) and exit without running"),
          threads: Optional[int] = typer.Option(None, "--threads", min=1,
                                                help="threads for the SPH kernels and for each LAMMPS run, over the "
                                                     "config's numerics.threads / run.threads (sets MDSPH_THREADS)")):
    """mdsph: MD-derived materials -> thermo-mechanically coupled SPH (exit codes: README).

    Global options go before the stage: mdsph [--threads N] [--print-config] STAGE CONFIG.yaml ...
    """
    import os
    import sys

    if threads is not None:
        os.environ["MDSPH_THREADS"] = str(threads)
        os.environ["NUMBA_NUM_THREADS"] = str(threads)   # before numba starts (stages import it lazily)
    if print_config:
        from . import stage as _stage

        _stage.PRINT_CONFIG = True

    argv = sys.argv[1:]
    for i, a in enumerate(argv):
        empty = (a in ("--out", "-o") and i + 1 < len(argv) and argv[i + 1].strip() == "") or \
            (a.startswith("--out=") and a[len("--out="):].strip() == "")
        if empty:
            from .stage import fail

            fail("--out '': an empty output directory name is not allowed (give a directory, or '.' for "
                 "the working directory)", 2)


OutOpt = typer.Option(None, "--out", "-o", help="output directory (default runs/<stage>/<config name>)")
SetOpt = typer.Option(None, "--set", "-s", help="override a config key: dotted.key=value (repeatable; values parsed as YAML)")
QuietOpt = typer.Option(False, "--quiet", "-q", help="no progress bars or chatter (batch use)")
ForceOpt = typer.Option(False, "--force", help="overwrite an output directory that holds a finished run")


@app.command()
def simulate(config: Path = typer.Argument(..., help="scene YAML (see docs/config-reference.md)"),
             out: Optional[Path] = OutOpt, set_: Optional[List[str]] = SetOpt,
             quiet: bool = QuietOpt, force: bool = ForceOpt,
             resume: bool = typer.Option(True, "--resume/--no-resume",
                                         help="continue from checkpoint.h5 in --out if one is there (default)")):
    """Run an SPH scene: particles, physics, time control, probes -> H5MD, VTU + PVD, plots.

    Scene keys (all SI): name, dimension, resolution{dx, h | h_over_dx}, materials{NAME: {card |
    density, specific_heat, conductivity, youngs_modulus, poisson_ratio, thermal_expansion}},
    bodies[{name, material, box{lower, upper}, initial_temperature}], temperature_boundaries,
    heat_sources, physics, time{end, dt, dt_fraction, integrator, outputs}, probes, numerics,
    analysis. Full reference: docs/config-reference.md (mdsph config-reference).
    """
    from sphsolver.scene import Scene
    from sphsolver.simulate import run_scene

    resume_flag = resume and not force

    def runner(cfg, resolved, out_dir, config_path, quiet_):
        payload = run_scene(cfg, out_dir, scene_path=config_path, quiet=quiet_, resume=resume_flag)
        return payload

    run_stage("simulate", config, Scene, runner, out=out, overrides=set_ or [], quiet=quiet, force=force)


@app.command("insulation-report")
def insulation_report(config: Path = typer.Argument(..., help="report YAML: the four run dirs (see configs/reports/)"),
                      out: Optional[Path] = OutOpt, set_: Optional[List[str]] = SetOpt,
                      quiet: bool = QuietOpt, force: bool = ForceOpt):
    """The paper's insulation study (its Sec. 5): bare vs insulated aluminium plate against the FDM references
    (markdown + PNGs: midline temperatures, field maps, the paper's stated checks)."""
    from sphsolver.insulation_report import InsulationReportConfig, make_report

    def runner(cfg, resolved, out_dir, config_path, quiet_):
        return make_report(cfg, out_dir)

    run_stage("insulation_report", config, InsulationReportConfig, runner, out=out, overrides=set_ or [],
              quiet=quiet, force=force)


@app.command("config-reference")
def config_reference(out: Path = typer.Option(Path("docs/config-reference.md"), "--out", "-o",
                                             help="file to write (default docs/config-reference.md)")):
    """Write the key-by-key reference of every config model (generated from the pydantic models)."""
    from mdsph.artefacts import atomic_write_text
    from mdsph.config import model_reference
    from sphsolver.scene import Scene

    parts = ["# Config reference", "",
             "Generated by `mdsph config-reference` from the pydantic models; do not edit by hand.",
             "All quantities SI. Any key can be overridden on the command line with `--set dotted.key=value`.", ""]
    parts.append(model_reference("simulate: scene file", Scene))
    for title, model in _extra_models():
        parts.append(model_reference(title, model))
    from mdsph.errors import OutputDirError
    from .stage import fail

    try:
        if str(out).strip() == "":
            raise OutputDirError("--out '': an empty file name is not allowed")
        if out.is_dir():
            raise OutputDirError(f"{out}: is a directory; config-reference --out takes a file name "
                                 f"(e.g. {out / 'config-reference.md'})")
        if out.is_symlink():
            raise OutputDirError(f"{out}: is a symbolic link; refusing to write through it")
        if out.parent.exists() and not out.parent.is_dir():
            raise OutputDirError(f"{out.parent}: is not a directory")
        atomic_write_text(out, "\n".join(parts))
    except OutputDirError as exc:
        fail(str(exc), exc.exit_code)
    except OSError as exc:
        fail(f"{out}: cannot write ({exc.strerror or exc})", 4 if exc.errno in (28, 27, 122) else 2)
    typer.echo(f"wrote {out}")


def _extra_models():
    """Config models of other stages, registered by their modules (MD, fit, ...)."""
    from . import registry

    registry.register("insulation-report", "sphsolver.insulation_report:InsulationReportConfig")
    return registry.models()


# --- stage modules register their commands below (one import line each) ---
from . import fit_command  # noqa: E402,F401
from . import md_commands  # noqa: E402,F401
from . import study_command  # noqa: E402,F401
from . import fdm_command  # noqa: E402,F401
from . import plan_command  # noqa: E402,F401
