"""Adapters from the common runner signature (``mdsph.stages``) to each stage's own driver::

    runner(cfg, resolved, out_dir, config_path, quiet, *, force=False, resume=True) -> payload
"""
from __future__ import annotations

from pathlib import Path


def run_simulate(cfg, resolved, out_dir: Path, config_path: str, quiet: bool, *, force: bool = False,
                 resume: bool = True) -> dict:
    from sphsolver import plot_worker

    plot_worker.start()   # fork before numba/scipy load: matplotlib's import overlaps the solver's start-up
    from sphsolver.simulate import run_scene

    return run_scene(cfg, out_dir, scene_path=config_path, quiet=quiet, resume=resume and not force)


def run_insulation_report(cfg, resolved, out_dir: Path, config_path: str, quiet: bool, *, force: bool = False,
                          resume: bool = True) -> dict:
    from sphsolver.insulation_report import make_report

    return make_report(cfg, out_dir)


def run_study_stage(cfg, resolved, out_dir: Path, config_path: str, quiet: bool, *, force: bool = False,
                    resume: bool = True) -> dict:
    from .study import run_study

    return run_study(cfg, out_dir, study_path=config_path, quiet=quiet, force=force)


def _md(module: str, function: str):
    def run(cfg, resolved, out_dir: Path, config_path: str, quiet: bool, *, force: bool = False,
            resume: bool = True) -> dict:
        import importlib

        fn = getattr(importlib.import_module(module), function)
        return fn(cfg, out_dir, quiet=quiet, force=force, config_path=config_path)

    run.__name__ = run.__qualname__ = function
    run.__doc__ = f"MD stage driver {module}.{function} under the common runner signature."
    return run


run_equilibrate = _md("mdprops.stages.equilibrate", "run_equilibrate")
run_tensile = _md("mdprops.stages.tensile", "run_tensile")
run_bulk = _md("mdprops.stages.bulk", "run_bulk")
run_conductivity = _md("mdprops.stages.conductivity", "run_conductivity")
run_expansion = _md("mdprops.stages.expansion", "run_expansion")
