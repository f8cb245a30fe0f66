#!/usr/bin/env bash
# Quick start on a fresh machine with Python >= 3.10:
#   bash quickstart.sh budget [options]   set up, then run the default torque budget
#   bash quickstart.sh test [pytest args] set up, then lint, type-check and run the test suite
#                                         (-m "not browser" skips the chromium tests)
#   bash quickstart.sh bench [--quick]    set up with the comparison tools (and, for the full
#                                         run, Drake), then run the benchmarks
set -euo pipefail
cd "$(dirname "$0")"

if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
  .venv/bin/pip install --quiet --upgrade pip
fi
# The tests use every optional extra: MuJoCo, Dask, matplotlib, DAQP.
EXTRAS="test,sim,dist,plot,fast"

case "${1:-}" in
  budget)
    shift
    .venv/bin/pip install --quiet --editable .
    exec .venv/bin/statics budget "$@"
    ;;
  test)
    shift
    .venv/bin/pip install --quiet --editable ".[$EXTRAS]"
    if ! command -v chromium >/dev/null 2>&1; then
      echo "Installing Debian's chromium for the browser tests..."
      if [ "$(id -u)" -eq 0 ]; then sudo=""; else sudo="sudo"; fi
      $sudo apt-get update -qq && $sudo apt-get install -y -qq chromium >/dev/null
    fi
    .venv/bin/ruff check .
    .venv/bin/ruff format --check .
    .venv/bin/mypy statics robots benchmarks
    status=0
    .venv/bin/python -m pytest "$@" || status=$?
    if [ "$status" -eq 5 ]; then  # pytest's "no tests collected" is a failure here
      echo "quickstart.sh test: pytest collected no tests (arguments: $*)" >&2
      exit 1
    fi
    exit "$status"
    ;;
  bench)
    shift
    .venv/bin/pip install --quiet --editable ".[$EXTRAS,bench]"
    # Drake, the peer of the budget and the sweep, for the full run only (never for
    # --quick or the tests); without it those rows say "not measured" and the rest runs.
    case " $* " in
      *" --quick "*|*" --render "*) ;;
      *)
        if ! .venv/bin/python -c "import pydrake" 2>/dev/null; then
          echo "Installing Drake (pip install drake) for the benchmarks' full run..."
          .venv/bin/pip install --quiet drake \
            || echo "Drake could not be installed: its benchmark rows will say so" >&2
        fi
        ;;
    esac
    exec .venv/bin/python -m benchmarks "$@"
    ;;
  *)
    echo "usage: bash quickstart.sh budget [options] | test [pytest args] | bench [--quick]" >&2
    exit 2
    ;;
esac
