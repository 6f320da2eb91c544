"""User-facing errors: the CLI prints their message (no traceback) and exits non-zero."""


class MdsphError(Exception):
    """Base class: something the user can fix (config, inputs, environment)."""

    exit_code = 2


class ConfigError(MdsphError):
    """A config file that does not parse or validate."""


class ArtefactError(MdsphError):
    """An input artefact that is missing, corrupt, of the wrong kind or version."""


class OutputDirError(MdsphError):
    """The output directory cannot be used (not writable, holds a finished run)."""


class InstabilityError(MdsphError):
    """A run went unstable; the message names step, field and location."""

    exit_code = 3


class StabilityLimitError(MdsphError):
    """A user time step above the stability limit."""


class LimitError(MdsphError):
    """A run whose estimated cost (particles, steps, memory, output size, grid points) is above
    a documented limit; the message holds the estimate and the key that raises the limit."""

    exit_code = 5


class LockedError(OutputDirError):
    """Another mdsph run holds the output directory's lock."""

    exit_code = 6


class OutputWriteError(MdsphError):
    """Writing an output failed (disk full, file-size limit, I/O error); the previous state is kept."""

    exit_code = 4


#: exit codes of the console script (README "Exit codes")
EXIT_CODES = {
    0: "success",
    1: "internal error (a bug: please report it; MDSPH_DEBUG=1 shows the traceback)",
    2: "invalid config, input artefact or output directory (the message names file, key and value)",
    3: "the run went unstable (diagnostic summary and last good outputs kept)",
    4: "writing an output failed: disk full, file-size limit, I/O error (previous state kept)",
    5: "refused by a cost limit (particles, steps, memory, output size, grid points; raise it with limits.*)",
    6: "the output directory is locked by another running mdsph command",
    130: "interrupted by SIGINT (Ctrl-C); re-run the same command to resume",
    143: "terminated by SIGTERM; re-run the same command to resume",
}


def as_interrupt(exc: BaseException) -> KeyboardInterrupt | None:
    """The KeyboardInterrupt (SIGINT) or Terminated (SIGTERM) behind ``exc``: a signal whose
    handler raised while a compiled (numba) function was returning surfaces as
    ``SystemError: ... returned a result with an exception set`` with the interrupt as cause."""
    seen = 0
    while exc is not None and seen < 6:
        if isinstance(exc, KeyboardInterrupt):
            return exc
        if not isinstance(exc, SystemError) and seen > 0:
            return None
        exc = exc.__cause__ or exc.__context__
        seen += 1
    return None
