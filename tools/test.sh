#!/usr/bin/env bash
# The README's second command: set up, lint, run the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
.venv/bin/ruff check .
.venv/bin/ruff format --check .
set +e
# two worker processes (pytest-xdist): most tests wait on a server or a subprocess, so two
# overlap well even on two cores (648 tests: 7 min against 15 serially); ZENSTAGE_TEST_WORKERS=0
# runs them in this process
.venv/bin/python -m pytest -n "${ZENSTAGE_TEST_WORKERS:-2}" "$@"
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
  echo "pytest collected no tests" >&2
  exit 1
fi
exit "$rc"
