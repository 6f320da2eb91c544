"""``mdsph`` console script (``cli.main:app``): assembles the command modules.

Every stage: ``mdsph STAGE CONFIG.yaml [--out DIR] [--set dotted.key=value ...] [--quiet]``.
The stages come from the one stage table ``mdsph.stages``; nothing imports this module.
"""
from __future__ import annotations

from . import docs_command, plan_command, stage_commands  # noqa: F401  (each adds its commands)
from .app import app

__all__ = ["app"]
