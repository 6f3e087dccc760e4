#!/usr/bin/env bash
# Creates (idempotently) the reference virtual environment with the pinned LAMMPS wheel.
# Usage: bash reference/setup_venv.sh [VENV_DIR]   (default: reference/.venv)
# Afterwards run LAMMPS through reference/env.sh, which sets LD_LIBRARY_PATH for libmpi.so.12.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venv="${1:-$here/.venv}"
stamp="$venv/.requirements.sha256"
want="$(sha256sum "$here/requirements.txt" | cut -d' ' -f1)"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  exit 0
fi
python3 -m venv "$venv"
"$venv/bin/python" -m pip install -q --upgrade pip
"$venv/bin/python" -m pip install -q -r "$here/requirements.txt"
LD_LIBRARY_PATH="$venv/lib" "$venv/bin/python" -c "import lammps; l = lammps.lammps(cmdargs=['-log','none','-screen','none']); assert l.has_style('pair','gran/hooke/history'); print('LAMMPS', l.version())"
echo "$want" > "$stamp"
