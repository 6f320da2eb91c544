"""Helpers of the fit tests: synthetic artefacts, the CLI, analytic least-squares errors."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from mdprops.fit.fitting import window_mask
from support.synthetic_md import Synthetic, fit_config_text, write_all

ROOT = Path(__file__).resolve().parents[2]
MDSPH = Path(sys.executable).parent / "mdsph"
#: a coefficient must lie within K_SIGMA analytic standard errors of the truth
#: (two-sided normal tail 5.7e-7 per check: a false failure is practically impossible,
#: while a wrong sign/unit/window moves it by far more)
K_SIGMA = 5.0


def run_mdsph(*args, timeout=300):
    return subprocess.run([str(MDSPH), *map(str, args)], capture_output=True, text=True,
                          cwd=ROOT, timeout=timeout)


def make_inputs(root: Path, syn: Synthetic | None = None, **top) -> tuple[dict, Path]:
    dirs = write_all(root / "md", syn)
    cfg = root / "fit.yaml"
    cfg.write_text(fit_config_text(dirs, **top))
    return dirs, cfg


def card(out: Path) -> dict:
    return json.loads((Path(out) / "card.json").read_text())


def ols_stderr(x, degree: int, sigma: float) -> np.ndarray:
    """Analytic standard errors of OLS polynomial coefficients (highest power first) for iid
    noise of standard deviation ``sigma``: sqrt(diag(sigma^2 (X^T X)^-1))."""
    return np.sqrt(np.diag(ols_cov(x, degree, sigma)))


def ols_cov(x, degree: int, sigma: float) -> np.ndarray:
    """sigma^2 (X^T X)^-1, from numpy's own polyfit (independent of mdprops.fit.fitting)."""
    x = np.asarray(x, dtype=float)
    _, cov = np.polyfit(x, np.zeros_like(x), degree, cov="unscaled")
    return sigma ** 2 * cov


def window_points(x, lower=None, upper=None, trim_start=0.0, trim_end=0.0):
    x = np.asarray(x, dtype=float)
    return x[window_mask(x, lower, upper, trim_start, trim_end)]
