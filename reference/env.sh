#!/usr/bin/env bash
# Runs a command with the reference venv: its bin/ first on PATH and LD_LIBRARY_PATH=<venv>/lib
# (libmpi.so.12 of the mpich wheel, REFERENCE.md). Venv: $FRICJAM_VENV, default reference/.venv.
#   reference/env.sh python reference/driver.py SCENE.json OUT.h5
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venv="${FRICJAM_VENV:-$here/.venv}"
if [ ! -x "$venv/bin/python" ]; then
  echo "no reference venv at $venv: run reference/setup_venv.sh (or set FRICJAM_VENV)" >&2
  exit 2
fi
export FRICJAM_VENV="$venv"
export LD_LIBRARY_PATH="$venv/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export PATH="$venv/bin:$PATH"
exec "$@"
