#!/usr/bin/env bash
# Writes the many-body scenes fixtures/scenes/shear_*.json and static_*.json with the engine
# (`fricjam scene generate`, deterministic for the seeds below). Their LAMMPS fixtures:
# reference/regenerate.sh NAME. Sizes: ~64 N bytes per frame (reference/SCENES.md 5).
# Sheared scenes start just before a box flip (initial strain 0.49 at 1e-2: flips at strain
# 0.5, 1.5, 2.5 within 5000 steps; 0.45 at 1e-3: one flip at step 1000 of 4000).
set -euo pipefail
cd "$(dirname "$0")/.."
gen() { cargo run --release -q -- scene generate "$@"; }
for mu in 2 0; do
  gen --name shear_n64_phi080_r1e-2_mu$mu  --n 64  --phi 0.80 --rate 1e-2 --mu $mu --seed 1 --initial-strain 0.49 --preshear-steps 2000 --steps 5000 --output-every 25
  gen --name shear_n64_phi080_r1e-3_mu$mu  --n 64  --phi 0.80 --rate 1e-3 --mu $mu --seed 2 --initial-strain 0.45 --preshear-steps 2000 --steps 4000 --output-every 20
  gen --name shear_n512_phi080_r1e-2_mu$mu --n 512 --phi 0.80 --rate 1e-2 --mu $mu --seed 3 --initial-strain 0.49 --preshear-steps 2000 --steps 5000 --output-every 250
  gen --name shear_n512_phi080_r1e-3_mu$mu --n 512 --phi 0.80 --rate 1e-3 --mu $mu --seed 4 --initial-strain 0.45 --preshear-steps 2000 --steps 4000 --output-every 200
done
gen --name static_n256_phi084_mu2 --n 256 --phi 0.84 --rate 0 --mu 2 --seed 5 --preshear-steps 200 --steps 2000 --output-every 100
