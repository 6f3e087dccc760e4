#!/usr/bin/env python3
"""Times LAMMPS on a scene: the scene's particles sheared for N steps on R MPI ranks.

    python3 reference/bench.py SCENE.json --steps N --ranks R [--json] [--rate G]
                               [--sample-every S] [--skin SKIN] [--keep DIR]

Runs `<venv>/bin/mpiexec -n R <site-packages>/lammps/lmp -in in.bench` with the same LAMMPS
set-up as driver.py (gran/hooke/history, nve/sphere disc, enforce2d, fix deform ... remap v
flip yes, temp/deform) and no per-atom output. loop_s is LAMMPS's own "Loop time" of the run
(set-up, data file reading and MPI start excluded). sigma_mean and pressure_mean are means of
-P_xy and (P_xx + P_yy)/2 (compute pressure with temp/deform) sampled every S steps at steps
S, 2S, ..., N (step 0 excluded). Standard library only: runs under any python3; the venv is
$FRICJAM_VENV (default reference/.venv). Prints one JSON object with --json, else a summary.
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import scene as sc  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("--steps", type=int, help="steps to run (default: the scene's)")
    ap.add_argument("--ranks", type=int, default=1)
    ap.add_argument("--rate", type=float, help="shear rate (default: the scene's)")
    ap.add_argument("--sample-every", type=int, default=100)
    ap.add_argument("--skin", type=float, default=sc.DEFAULT_SKIN)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--keep", help="keep the LAMMPS work folder here")
    a = ap.parse_args()

    s, _ = sc.load_scene(a.scene)
    if a.rate is not None:
        s["shear_rate"] = a.rate
    steps = int(s["steps"] if a.steps is None else a.steps)
    every = max(1, min(a.sample_every, steps)) if steps > 0 else 1
    n = len(s["particles"]["id"])
    work = a.keep or tempfile.mkdtemp(prefix="fricjam-bench-")
    os.makedirs(work, exist_ok=True)
    try:
        sc.write_data_file(s, os.path.join(work, "scene.data"))
        cmds = sc.setup_commands(s, "scene.data", skin=a.skin)
        cmds += [
            "fix samp all ave/time %d 1 %d c_ptot[1] c_ptot[2] c_ptot[4] file samples.txt "
            "format \" %%.17g\"" % (every, every),
            "run %d" % steps,
        ]
        with open(os.path.join(work, "in.bench"), "w") as fh:
            fh.write("\n".join(cmds) + "\n")
        venv = sc.venv_dir()
        mpiexec = os.path.join(venv, "bin", "mpiexec")
        cmd = [mpiexec, "-n", str(a.ranks), sc.lmp_executable(), "-in", "in.bench",
               "-log", "log.lammps", "-screen", "none", "-nocite"]
        env = sc.venv_env()
        env.setdefault("OMP_NUM_THREADS", "1")
        res = subprocess.run(cmd, cwd=work, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, universal_newlines=True)
        log = open(os.path.join(work, "log.lammps")).read() if os.path.exists(
            os.path.join(work, "log.lammps")) else ""
        if res.returncode != 0:
            sys.stderr.write(res.stdout + "\n" + log[-3000:])
            sc.die("LAMMPS failed (exit %d); work folder %s" % (res.returncode, work))
        m = re.search(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms",
                      log)
        if not m:
            sc.die("no 'Loop time' line in the LAMMPS log (%s)" % work)
        loop_s, procs, nsteps, atoms = float(m.group(1)), int(m.group(2)), int(m.group(3)), int(m.group(4))
        if procs != a.ranks or nsteps != steps or atoms != n:
            sc.die("log says %d procs, %d steps, %d atoms" % (procs, nsteps, atoms))
        ver = re.search(r"LAMMPS \(([^)]*)\)", log)
        samples = []
        with open(os.path.join(work, "samples.txt")) as fh:
            for line in fh:
                if line.startswith("#") or not line.strip():
                    continue
                v = [float(t) for t in line.split()]
                if int(v[0]) > 0:
                    samples.append(v)
        k = len(samples)
        sigma = sum(-v[3] for v in samples) / k if k else float("nan")
        press = sum(0.5 * (v[1] + v[2]) for v in samples) / k if k else float("nan")
        out = {
            "ranks": a.ranks, "steps": steps, "atoms": atoms, "loop_s": loop_s,
            "atom_steps_per_s": atoms * steps / loop_s if loop_s > 0 else float("nan"),
            "steps_per_s": steps / loop_s if loop_s > 0 else float("nan"),
            "sigma_mean": sigma, "pressure_mean": press, "n_samples": k,
            "sample_every": every, "shear_rate": float(s["shear_rate"]),
            "dt": float(s["dt"]), "skin": a.skin,
            "lammps_version": ver.group(1) if ver else "unknown",
            "scene": os.path.abspath(a.scene),
        }
    finally:
        if a.keep is None:
            shutil.rmtree(work, ignore_errors=True)
    if a.json:
        print(json.dumps(out))
    else:
        print("LAMMPS %s: %d atoms, %d steps on %d rank(s): loop %.3f s, %.3g atom-steps/s, "
              "sigma %.6g, p %.6g (%d samples)" % (out["lammps_version"], atoms, steps, a.ranks,
                                                  loop_s, out["atom_steps_per_s"], sigma, press, k))


if __name__ == "__main__":
    main()
