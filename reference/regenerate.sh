#!/usr/bin/env bash
# Regenerates the LAMMPS fixtures fixtures/lammps/NAME.h5 from every scene fixtures/scenes/NAME.json
# (idempotent: the output is bit-for-bit the same for the pinned LAMMPS on the same machine).
#   reference/regenerate.sh                 regenerate all fixtures, then check their layout
#   reference/regenerate.sh NAME ...        only these scenes
#   reference/regenerate.sh --verify [NAME ...]
#                                           run LAMMPS into a temp folder and compare bit for bit
#                                           with the committed fixtures (exit 1 on a difference)
# Venv: $FRICJAM_VENV (default reference/.venv), created by reference/setup_venv.sh if missing.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
cd "$repo"
verify=0
if [ "${1:-}" = "--verify" ]; then verify=1; shift; fi
export FRICJAM_VENV="${FRICJAM_VENV:-$repo/reference/.venv}"
bash reference/setup_venv.sh "$FRICJAM_VENV"
# the analytic few-body scenes (no-op unless make_scenes.py changed)
python3 reference/make_scenes.py >/dev/null
if [ $# -gt 0 ]; then
  scenes=(); for n in "$@"; do scenes+=("fixtures/scenes/$n.json"); done
else
  scenes=(fixtures/scenes/*.json)
fi
if [ $verify = 1 ]; then
  out="$(mktemp -d)"; trap 'rm -rf "$out"' EXIT
else
  out=fixtures/lammps; mkdir -p "$out"
fi
for s in "${scenes[@]}"; do
  name="$(basename "$s" .json)"
  echo "LAMMPS: $name"
  reference/env.sh python reference/driver.py "$s" "$out/$name.h5" \
    --command "reference/regenerate.sh $name   # = reference/env.sh python reference/driver.py fixtures/scenes/$name.json fixtures/lammps/$name.h5"
done
if [ $verify = 1 ]; then
  status=0
  for s in "${scenes[@]}"; do
    name="$(basename "$s" .json)"
    reference/env.sh python reference/same_fixtures.py "$out/$name.h5" "fixtures/lammps/$name.h5" || status=1
  done
  exit $status
fi
h5=(); for s in "${scenes[@]}"; do h5+=("fixtures/lammps/$(basename "$s" .json).h5"); done
reference/env.sh python reference/check_fixture.py "${h5[@]}"
