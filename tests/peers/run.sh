#!/bin/sh
# Runs tests/peers/peers.py with the peers' interpreter; skips (exit 77) when scripts/setup could
# not make it (no network to PyPI, no python3 venv module).
#   run.sh PYTHON peers.py CASE --bin ... --source-dir ...
python=$1
shift
if [ ! -x "$python" ]; then
  echo "skipped: no $python (scripts/setup installs the Python peers into <build>/venv)"
  exit 77
fi
exec "$python" "$@"
