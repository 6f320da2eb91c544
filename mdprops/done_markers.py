"""Done markers of independent MD runs (``done.json`` in the run's work dir): below the chained
runner and the stages, which both read them."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Optional


def task_done(workdir: Path, script: Optional[str] = None, name: str = "run") -> Optional[dict]:
    """The done marker of a finished independent run, or None. With ``script``, a finished run is
    only reused when it was made by exactly that input (a changed config reruns it)."""
    p = Path(workdir) / "done.json"
    if script is not None:
        inp = Path(workdir) / f"{name}.in"
        if not inp.exists() or inp.read_text() != script:
            return None
    if p.exists():
        try:
            return json.loads(p.read_text())
        except ValueError:
            return None
    return None


def mark_done(workdir: Path, info: dict[str, Any]) -> None:
    from mdsph.artefacts import atomic_write_json

    atomic_write_json(Path(workdir) / "done.json", info)
