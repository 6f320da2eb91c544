#!/usr/bin/env bash
# Create (or refresh) the project's virtual environment in .venv from requirements.lock.
# Idempotent: does nothing when the lock file and pyproject.toml have not changed since
# the last successful install (stamp file .venv/.mdsph-stamp).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
want=$(cat requirements.lock pyproject.toml | sha256sum | cut -d' ' -f1)
if [ -f .venv/.mdsph-stamp ] && [ "$(cat .venv/.mdsph-stamp)" = "$want" ] && [ -x .venv/bin/mdsph ]; then
  exit 0
fi
die() { echo "[bootstrap] error: $*" >&2; exit 1; }
# what the pinned wheels need (requirements.lock: cp311 / manylinux_2_28 x86_64 wheels, no compiler)
command -v "$PY" >/dev/null 2>&1 || die "$PY not found; install Python 3.11 (Debian/Ubuntu: apt install python3 python3-venv) or set PYTHON=/path/to/python3.11"
"$PY" - <<'PYCHECK' || exit 1
import platform, sys
ok = True
if not ((3, 11) <= sys.version_info[:2] < (3, 13)):
    print(f"[bootstrap] error: Python {platform.python_version()} found; mdsph needs 3.11 or 3.12 "
          "(the lock is made with 3.11); set PYTHON=/path/to/python3.11", file=sys.stderr)
    ok = False
if platform.machine() != "x86_64":
    print(f"[bootstrap] error: {platform.machine()} machine; the pinned lammps/mpich wheels are x86_64 only",
          file=sys.stderr)
    ok = False
libc, ver = platform.libc_ver()
if libc != "glibc" or tuple(int(x) for x in (ver or "0.0").split(".")[:2]) < (2, 28):
    print(f"[bootstrap] error: {libc or 'unknown libc'} {ver}; the pinned wheels (manylinux_2_28) need glibc >= 2.28 "
          "(Debian 10+, Ubuntu 18.10+, RHEL 8+)", file=sys.stderr)
    ok = False
try:
    import ensurepip, venv  # noqa: F401  (Debian/Ubuntu ship them in python3-venv)
except ImportError:
    print("[bootstrap] error: the venv/ensurepip modules are missing; Debian/Ubuntu: apt install python3-venv "
          f"(or python{sys.version_info[0]}.{sys.version_info[1]}-venv)", file=sys.stderr)
    ok = False
sys.exit(0 if ok else 1)
PYCHECK
free_kb=$(df -Pk . | awk 'NR==2 {print $4}')
[ -x .venv/bin/python ] || [ "${free_kb:-0}" -ge 1300000 ] || die "about 1.1 GB of disk is needed for .venv; $((free_kb / 1024)) MB free here"
echo "[bootstrap] creating .venv with $($PY --version) and installing pinned dependencies (~1.1 GB, a few minutes)"
[ -x .venv/bin/python ] || "$PY" -m venv .venv || die "python -m venv failed; Debian/Ubuntu: apt install python3-venv"
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet -r requirements.lock
.venv/bin/python -m pip install --quiet --no-deps --no-build-isolation -e .
echo "$want" > .venv/.mdsph-stamp
echo "[bootstrap] done"
