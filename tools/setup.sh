#!/usr/bin/env bash
# Set up (or refresh) the project's virtual environment in .venv: Python >= 3.11, the package
# in editable mode with its test extras. Safe to run again; it only installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-python3}"
if ! "$PY" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
  echo "zenstage needs Python >= 3.11 (found: $("$PY" --version 2>&1)); set PYTHON=python3.11" >&2
  exit 2
fi
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
  .venv/bin/python -m pip install --quiet --upgrade pip > .venv/pip.log 2>&1 || { cat .venv/pip.log; exit 1; }
fi
stamp=.venv/.zenstage-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  echo "zenstage: installing into .venv (log: .venv/pip.log)"
  .venv/bin/python -m pip install --quiet -e ".[test]" >> .venv/pip.log 2>&1 || { cat .venv/pip.log; exit 1; }
  .venv/bin/python -c "import zenstage.server.sim.world, zenoh, pymunk, cv2" 
  touch "$stamp"
fi
# Python's bytecode of the package once (this sandbox runs with PYTHONDONTWRITEBYTECODE=1, so
# every command would compile it again), and the simulation's kernels ahead of time: worlds
# start without loading numba (`zenstage compile`; it says "up to date" when nothing changed)
.venv/bin/python -m compileall -q server client proxies tools worlds > /dev/null || true
.venv/bin/zenstage compile || echo "zenstage: kernels not compiled ahead of time; numba compiles them on first use" >&2
