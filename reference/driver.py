#!/usr/bin/env python3
"""Run a fricjam scene in LAMMPS (gran/hooke/history) and write what it saw to HDF5.

    LD_LIBRARY_PATH=<venv>/lib <venv>/bin/python reference/driver.py SCENE.json OUT.h5 [--skin S]

(or `reference/env.sh python reference/driver.py ...`). Layout and timing semantics of the
output: reference/SCENES.md.
"""

import argparse
import os
import shutil
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import scene as sc  # noqa: E402

try:
    import h5py
    import numpy as np
    import lammps
except ImportError as e:  # pragma: no cover
    sc.die("driver.py needs the reference venv (numpy, h5py, lammps): %s\n"
           "run: reference/env.sh python reference/driver.py ..." % e)

FORMAT_VERSION = 1

TILT_LAG_NOTE = (
    "LAMMPS (fix deform, remap v) updates the box tilt in end_of_step, after the force "
    "computation. Frame datasets x, y, vx, vy, omega, xy and the scalars are taken at the end "
    "of step n; fx, fy, torque at step n were computed in step n with positions x(n), "
    "half-step velocities v(n-1/2) = v(n) - dt/2 f(n) (omega likewise with I = m d^2/8) and the "
    "tilt xy_force[n], which is the tilt at the end of step n-1 (the tilt of the previous "
    "frame only when output_every = 1), possibly shifted by -/+ lx by a box flip in step n. "
    "xy_force[n] is read from LAMMPS at post_force of step n (fix external callback), so it is "
    "exactly the tilt the pair forces (and pxy_pair, n_contacts) used. At step 0 (setup) "
    "xy_force[0] = xy[0]. The lag makes the force LE offset smaller than the frame's by "
    "shear_rate*ly*dt (mod lx).")


def lammps_pip_version():
    try:
        from importlib.metadata import version
        return version("lammps")
    except Exception:
        return "unknown"


def parse_dump(path, n):
    """dump custom with columns id x y vx vy omegaz fx fy tqz c_ca, sorted by id."""
    steps, frames = [], []
    with open(path) as fh:
        while True:
            line = fh.readline()
            if not line:
                break
            if not line.startswith("ITEM: TIMESTEP"):
                raise RuntimeError("unexpected dump line %r" % line)
            steps.append(int(fh.readline()))
            fh.readline()
            nat = int(fh.readline())
            if nat != n:
                raise RuntimeError("dump has %d atoms, scene %d" % (nat, n))
            box = fh.readline()
            for _ in range(3):
                fh.readline()
            cols = fh.readline().split()[2:]
            rows = [fh.readline() for _ in range(n)]
            frames.append(np.array([[float(v) for v in r.split()] for r in rows]))
            del box
    return np.array(steps, dtype=np.int64), np.array(frames), cols


def parse_avetime(path):
    rows = []
    with open(path) as fh:
        for line in fh:
            if line.startswith("#") or not line.strip():
                continue
            rows.append([float(v) for v in line.split()])
    return np.array(rows)


def run(scene_path, out_path, skin=sc.DEFAULT_SKIN, keep=None, command=None):
    s, text = sc.load_scene(scene_path)
    p = s["particles"]
    n = len(p["id"])
    K = int(s["output_every"])
    nsteps = int(s["steps"])
    work = keep or tempfile.mkdtemp(prefix="fricjam-lmp-")
    os.makedirs(work, exist_ok=True)
    try:
        data = os.path.join(work, "scene.data")
        sc.write_data_file(s, data)
        lmp = lammps.lammps(cmdargs=["-log", os.path.join(work, "log.lammps"), "-screen", "none",
                                     "-nocite"])
        cmds = sc.setup_commands(s, data, skin=skin)
        dump = os.path.join(work, "dump.txt")
        avf = os.path.join(work, "scalars.txt")
        cmds += [
            # the tilt the pair forces of step n saw (post_force of step n; setup at step 0)
            "fix tiltprobe all external pf/callback %d 1" % K,
            "compute ca all contact/atom",
            "compute nca all reduce sum c_ca",
            "variable xy equal xy",
            "fix scal all ave/time %d 1 %d v_xy c_pke[4] c_ppair[4] c_ptot[1] c_ptot[2] "
            "c_ptot[4] c_tdef c_tdef[1] c_tdef[2] c_nca file %s format \" %%.17g\"" % (K, K, avf),
            "dump traj all custom %d %s id x y vx vy omegaz fx fy tqz c_ca" % (K, dump),
            "dump_modify traj sort id format float %.17g",
        ]
        for c in cmds:
            lmp.command(c)
        probe = {}

        def callback(caller, step, nlocal, tag, x, fext):
            fext[:] = 0.0
            probe[int(step)] = lmp.extract_global("xy") if sc.is_sheared(s) else 0.0

        lmp.set_fix_external_callback("tiltprobe", callback, None)
        lmp.command("run %d" % nsteps)
        version = lmp.version()
        lmp.close()

        steps, fr, cols = parse_dump(dump, n)
        want = ["id", "x", "y", "vx", "vy", "omegaz", "fx", "fy", "tqz", "c_ca"]
        if cols != want:
            raise RuntimeError("dump columns %r" % cols)
        av = parse_avetime(avf)
        if not np.array_equal(av[:, 0].astype(np.int64), steps):
            raise RuntimeError("scalar and dump steps differ")
        expect_steps = np.arange(0, nsteps + 1, K, dtype=np.int64)
        if not np.array_equal(steps, expect_steps):
            raise RuntimeError("frames at %r, expected %r" % (steps[:5], expect_steps[:5]))
        ids = fr[0, :, 0].astype(np.int64)
        if not np.array_equal(ids, np.sort(np.array(p["id"], dtype=np.int64))):
            raise RuntimeError("dump ids differ from scene ids")
        order = np.argsort(np.array(p["id"]))
        diam = np.array(p["diameter"], dtype=np.float64)[order]
        xy_force = np.array([probe[int(t)] for t in steps])

        lx, ly = float(s["box"]["lx"]), float(s["box"]["ly"])
        gn, gt = sc.lammps_gammas(s)
        with h5py.File(out_path, "w", libver=("v110", "latest")) as h:
            def put(name, arr, dtype=np.float64):
                arr = np.ascontiguousarray(arr, dtype=dtype)
                if arr.size > 64:
                    h.create_dataset(name, data=arr, chunks=arr.shape, compression="gzip",
                                     compression_opts=9, shuffle=True, track_times=False)
                else:
                    h.create_dataset(name, data=arr, track_times=False)
            put("step", steps, np.int64)
            put("time", steps * float(s["dt"]))
            put("xy", av[:, 1])
            put("xy_force", xy_force)
            put("id", ids, np.int64)
            put("diameter", diam)
            for name, col in (("x", 1), ("y", 2), ("vx", 3), ("vy", 4), ("omega", 5),
                              ("fx", 6), ("fy", 7), ("torque", 8)):
                put(name, fr[:, :, col])
            put("contacts_per_atom", fr[:, :, 9], np.int32)
            put("pxy_kinetic", av[:, 2])
            put("pxy_pair", av[:, 3])
            put("pxx", av[:, 4])
            put("pyy", av[:, 5])
            put("pxy", av[:, 6])
            put("sigma", -av[:, 6])
            put("pressure", 0.5 * (av[:, 4] + av[:, 5]))
            put("temp", av[:, 7])
            # compute temp vector = KE tensor sum m v'_a v'_b (no 1/2)
            put("ke_trans", 0.5 * (av[:, 8] + av[:, 9]))
            put("n_contacts", np.rint(av[:, 10] / 2).astype(np.int64), np.int64)
            a = h.attrs
            a["format_version"] = FORMAT_VERSION
            a["lammps_version"] = "LAMMPS %d (pip lammps==%s)" % (version, lammps_pip_version())
            a["scene"] = text
            a["scene_name"] = s["name"]
            a["command"] = command or ("reference/env.sh python reference/driver.py %s %s"
                                       % (scene_path, out_path))
            a["units"] = ("LAMMPS units lj = the scene's units: m = 1, k_n = 1, time "
                          "sqrt(m/k_n); pressures per unit area (2D, volume = lx*ly)")
            a["tilt_lag_note"] = TILT_LAG_NOTE
            a["lx"] = lx
            a["ly"] = ly
            a["dt"] = float(s["dt"])
            a["shear_rate"] = float(s["shear_rate"])
            a["initial_tilt"] = sc.initial_tilt(s) if sc.is_sheared(s) else 0.0
            a["triclinic"] = int(sc.is_sheared(s))
            a["skin"] = float(skin)
            a["gamma_n_lammps"] = gn
            a["gamma_t_lammps"] = gt
            # work-folder paths replaced by WORK/ so that the file is reproducible
            a["lammps_input"] = "\n".join(cmds + ["run %d" % nsteps]).replace(
                work.rstrip("/") + "/", "WORK/")
    finally:
        if keep is None:
            shutil.rmtree(work, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("out")
    ap.add_argument("--skin", type=float, default=sc.DEFAULT_SKIN)
    ap.add_argument("--keep", help="keep LAMMPS work files (data, log, dump) in this folder")
    ap.add_argument("--command", help="regeneration command recorded in the file")
    a = ap.parse_args()
    run(a.scene, a.out, skin=a.skin, keep=a.keep, command=a.command)


if __name__ == "__main__":
    main()
