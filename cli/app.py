"""The Typer application and the options every stage command shares. Command modules add
their commands to :data:`app`; ``cli/main.py`` imports them all (nothing imports ``cli.main``)."""
from __future__ import annotations

from typing import Optional

import typer


def _exit_codes_epilog() -> str:
    from mdsph.errors import EXIT_CODES

    return "Exit codes: " + "; ".join(f"{k} {v}" for k, v in EXIT_CODES.items()) + "."


# rich_markup_mode=None: help text is printed as written (rich markup would eat "[[...]]", "[b]")
app = typer.Typer(add_completion=True, no_args_is_help=True, pretty_exceptions_show_locals=False,
                  rich_markup_mode=None,
                  help="mdsph: MD-derived materials -> thermo-mechanically coupled SPH.\n\n"
                       "mdsph [--threads N] [--print-config] STAGE CONFIG.yaml [--out DIR] "
                       "[--set dotted.key=value ...] [--quiet] [--force]",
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
    raw = os.environ.get("MDSPH_THREADS", "").strip()
    if raw and not (raw.isdigit() and int(raw) > 0):
        from .stage import fail

        fail(f"environment variable MDSPH_THREADS={raw!r}: must be a positive integer (the thread count), "
             f"or unset", 2)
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
