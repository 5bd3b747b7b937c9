#!/usr/bin/env bash
# snare_ros's two entry points: `./run.sh demo` (the simulated demo) and `./run.sh test` (the tests).
# Each first creates or refreshes .venv (idempotent: seconds when nothing changed).
set -euo pipefail
cd "$(dirname "$0")"
python=""
for candidate in python3.11 python3.12 python3.10 python3; do
  if command -v "$candidate" >/dev/null && "$candidate" -c 'import sys; sys.exit(not (3, 10) <= sys.version_info[:2] <= (3, 12))' 2>/dev/null; then
    python=$candidate; break
  fi
done
[ -n "$python" ] || { echo "snare_ros needs Python 3.10-3.12" >&2; exit 1; }
"$python" scripts/setup_env.py
export FASTRTPS_DEFAULT_PROFILES_FILE="$PWD/config/fastdds.xml" HF_HUB_OFFLINE=1
case "${1:-}" in
  demo) shift; exec .venv/bin/python -m snare_ros.demo "$@" ;;
  test) shift; .venv/bin/ruff check . && exec .venv/bin/python -m pytest "$@" ;;
  *) echo "usage: ./run.sh demo|test [args]" >&2; exit 2 ;;
esac
