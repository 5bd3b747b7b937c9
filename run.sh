#!/usr/bin/env bash
# snare_ros's two entry points: `./run.sh demo` (the simulated demo) and `./run.sh test` (the tests).
# Each first creates or refreshes .venv (idempotent: seconds when nothing changed).
set -euo pipefail
cd "$(dirname "$0")"
# The Python: $PYTHON if set (PYTHON=python3.12 ./run.sh test), else the one .venv was made with, else the
# first of python3, python3.11, python3.12, python3.10 that is 3.10-3.12.
supported() { command -v "$1" >/dev/null && "$1" -c 'import sys; sys.exit(not (3, 10) <= sys.version_info[:2] <= (3, 12))' 2>/dev/null; }
python="${PYTHON:-}"
if [ -z "$python" ]; then
  for candidate in .venv/bin/python python3 python3.11 python3.12 python3.10; do
    if supported "$candidate"; then python=$candidate; break; fi
  done
fi
supported "$python" || { echo "snare_ros needs Python 3.10-3.12${PYTHON:+ (PYTHON=$PYTHON is not)}" >&2; exit 1; }
"$python" scripts/setup_env.py
export FASTRTPS_DEFAULT_PROFILES_FILE="$PWD/config/fastdds.xml" HF_HUB_OFFLINE=1
case "${1:-}" in
  demo) shift; exec .venv/bin/python -m snare_ros.demo "$@" ;;
  test) shift; .venv/bin/ruff check . && exec .venv/bin/python -m pytest "$@" ;;
  *) echo "usage: ./run.sh demo|test [args]" >&2; exit 2 ;;
esac
