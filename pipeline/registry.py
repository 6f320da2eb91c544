"""Resolve the stage table's ``"module:attribute"`` names (``mdsph.stages``) lazily, so that
``mdsph --help`` imports no solver and a stage imports only what it uses."""
from __future__ import annotations

import importlib

from mdsph.stages import STAGES, StageSpec, stage


def _resolve(dotted: str):
    mod, _, attr = dotted.partition(":")
    return getattr(importlib.import_module(mod), attr)


def config_model(name: str | StageSpec):
    """The pydantic config model of a stage."""
    spec = name if isinstance(name, StageSpec) else stage(name)
    return _resolve(spec.config_model)


def runner(name: str | StageSpec):
    """The runner of a stage (common signature, see ``mdsph.stages``)."""
    spec = name if isinstance(name, StageSpec) else stage(name)
    return _resolve(spec.runner)


def models() -> list[tuple[str, type]]:
    """(title, model) of every stage in table order (for ``mdsph config-reference``)."""
    return [(s.title, config_model(s)) for s in STAGES]
