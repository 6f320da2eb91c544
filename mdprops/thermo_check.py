"""Check an MD run's thermo output against the state it was asked for (issue 13): a run whose
temperature is not finite or whose thermostatted temperature ends far from the target is not
"complete" -- the stage raises InstabilityError (exit 3, summary status "unstable")."""
from __future__ import annotations

import numpy as np

from mdsph.errors import InstabilityError

#: the thermostatted tail mean must lie within max(REL_TOL * target, ABS_TOL_K) of the target
REL_TOL = 0.25
ABS_TOL_K = 25.0
#: smoke configs (a few hundred steps, not physical) only have to be within a factor 10
SMOKE_REL_TOL = 9.0
#: highest temperature an MD config may ask for [K]
MAX_TEMPERATURE_K = 1.0e5


def check_temperature(temp, target, where: str, tail_fraction: float = 0.5, smoke: bool = False) -> float:
    """Tail mean of ``temp``; raises InstabilityError when it is non-finite or off target
    (``smoke``: reduced runs that cannot equilibrate only have to be within a factor 10).
    ``target``: a number, or one target per thermo row (a ramp: the tail is compared with the
    ramp's mean over the same rows, not with its end point)."""
    temp = np.asarray(temp, dtype=float)
    tgt = np.broadcast_to(np.asarray(target, dtype=float), temp.shape) if temp.size else np.zeros(0)
    if temp.size == 0:
        raise InstabilityError(f"{where}: the run wrote no thermo output")
    if not np.all(np.isfinite(temp)):
        i = int(np.argmax(~np.isfinite(temp)))
        raise InstabilityError(f"{where}: temperature is {temp[i]} at thermo row {i}; the MD run went unstable")
    n = max(1, int(round(temp.size * tail_fraction)))
    mean = float(temp[-n:].mean())
    target = float(tgt[-n:].mean())
    tol = max((SMOKE_REL_TOL if smoke else REL_TOL) * target, ABS_TOL_K)
    if abs(mean - target) > tol:
        raise InstabilityError(f"{where}: mean temperature {mean:.6g} K over the last {n} thermo rows is off the "
                               f"requested {target:.6g} K by more than {tol:.3g} K; the run did not reach the "
                               f"requested state (check the time step, thermostat damping and structure)")
    return mean
