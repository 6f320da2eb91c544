"""The Typer application and the options every stage command shares. Command modules add
their commands to :data:`app`; ``cli/main.py`` imports them all (nothing imports ``cli.main``)."""
from __future__ import annotations

import typer

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_show_locals=False,
                  help="mdsph: MD-derived materials -> thermo-mechanically coupled SPH.")


@app.callback()
def _main():
    """mdsph: MD-derived materials -> thermo-mechanically coupled SPH (exit codes: README)."""
    import sys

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
