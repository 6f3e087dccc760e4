#!/usr/bin/env python3
"""Reads LAMMPS fixtures back and checks that their layout is what reference/SCENES.md says.

    reference/env.sh python reference/check_fixture.py [FIXTURE.h5 ...]   (default: all of fixtures/lammps)

For scenes with mu = 0 it also recomputes every pair force with numpy from the frame's positions,
half-step velocities v(n) - dt/2 f(n) and the tilt xy_force[n], and requires agreement to
round-off: this pins down the timing semantics (forces at frame n belong to the positions of
frame n and to the lagged tilt). With the frame's own tilt xy[n] instead the forces of contacts
across the y boundary disagree; the script reports how much. Exit status 1 on any failure.
"""

import glob
import json
import os
import sys

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)

FRAME_NxF = ("x", "y", "vx", "vy", "omega", "fx", "fy", "torque", "contacts_per_atom")
FRAME_F = ("step", "time", "xy", "xy_force", "pxy_kinetic", "pxy_pair", "pxy", "pxx", "pyy",
           "sigma", "pressure", "temp", "ke_trans", "n_contacts")
ATTRS = ("format_version", "lammps_version", "scene", "scene_name", "command", "units",
         "tilt_lag_note", "lx", "ly", "dt", "shear_rate", "initial_tilt", "triclinic", "skin",
         "gamma_n_lammps", "gamma_t_lammps", "lammps_input")


def frictionless_forces(x, y, vx, vy, d, lx, ly, xy, rate, kn, gn_l):
    """Pair forces of gran/hooke/history with mu = 0 (normal spring-dashpot only)."""
    n = len(x)
    fx = np.zeros(n)
    fy = np.zeros(n)
    r = 0.5 * d
    for i in range(n):
        dy = y[i] - y
        k = np.rint(dy / ly)
        dy = dy - k * ly
        dx = x[i] - x - k * xy
        dx = dx - lx * np.rint(dx / lx)
        dvx = vx[i] - (vx + k * rate * ly)
        dvy = vy[i] - vy
        rsq = dx * dx + dy * dy
        rs = r[i] + r
        m = (rsq < rs * rs)
        m[i] = False
        rr = np.sqrt(rsq[m])
        vnnr = dvx[m] * dx[m] + dvy[m] * dy[m]
        ccel = kn * (rs[m] - rr) / rr - 0.5 * gn_l * vnnr / rsq[m]   # meff = 1/2
        fx[i] = np.sum(dx[m] * ccel)
        fy[i] = np.sum(dy[m] * ccel)
    return fx, fy


def check(path):
    errors = []
    h = h5py.File(path, "r")
    for a in ATTRS:
        if a not in h.attrs:
            errors.append("attr %s missing" % a)
    scene = json.loads(h.attrs["scene"])
    n = len(scene["particles"]["id"])
    K, steps = scene["output_every"], scene["steps"]
    F = steps // K + 1
    for name in FRAME_NxF:
        if name not in h or h[name].shape != (F, n):
            errors.append("%s: shape %s, want %s" % (name, h[name].shape if name in h else None,
                                                    (F, n)))
    for name in FRAME_F:
        if name not in h or h[name].shape != (F,):
            errors.append("%s: shape %s, want %s" % (name, h[name].shape if name in h else None,
                                                    (F,)))
    if errors:
        return errors
    step = h["step"][:]
    if not np.array_equal(step, np.arange(0, steps + 1, K)):
        errors.append("step is not 0, K, 2K, ...")
    ids = h["id"][:]
    if not np.array_equal(ids, np.sort(scene["particles"]["id"])):
        errors.append("id is not the sorted scene ids")
    order = np.argsort(scene["particles"]["id"])
    if not np.array_equal(h["diameter"][:], np.array(scene["particles"]["diameter"])[order]):
        errors.append("diameter differs from the scene")
    for name in FRAME_NxF[:-1] + FRAME_F[1:-1]:
        if h[name].dtype != np.float64:
            errors.append("%s is %s, want float64" % (name, h[name].dtype))
    # frame 0 is the scene state (orthogonal box: exactly; triclinic: after LAMMPS's remap)
    p = scene["particles"]
    for name, key in (("vx", "vx"), ("vy", "vy"), ("omega", "omega"), ("y", "y")):
        if not np.array_equal(h[name][0], np.array(p[key], dtype=float)[order]):
            if not (name == "y" and h.attrs["triclinic"]):
                errors.append("%s[0] differs from the scene" % name)
    lx, ly = h.attrs["lx"], h.attrs["ly"]
    xl = np.array(p["x"], dtype=float)[order]
    dxm = h["x"][0] - xl
    dxm -= lx * np.rint(dxm / lx)
    if np.max(np.abs(dxm)) > 1e-12 * max(lx, 1.0):
        errors.append("x[0] differs from the scene beyond lamda round-off")
    if not h.attrs["triclinic"] and not np.array_equal(h["x"][0], xl):
        errors.append("x[0] differs from the scene (orthogonal box)")
    # scalar consistency
    if not np.array_equal(h["sigma"][:], -h["pxy"][:]):
        errors.append("sigma != -pxy")
    tot = h["pxy_kinetic"][:] + h["pxy_pair"][:]
    if np.max(np.abs(tot - h["pxy"][:])) > 1e-12 * max(1e-300, np.max(np.abs(h["pxy"][:]))):
        errors.append("pxy != pxy_kinetic + pxy_pair")
    if not np.array_equal(2 * h["n_contacts"][:], h["contacts_per_atom"][:].sum(axis=1)):
        errors.append("n_contacts != sum(contacts_per_atom)/2")
    rate = h.attrs["shear_rate"]
    dt = h.attrs["dt"]
    ke = 0.5 * ((h["vx"][:] - rate * h["y"][:]) ** 2 + h["vy"][:] ** 2).sum(axis=1)
    if np.max(np.abs(ke - h["ke_trans"][:])) > 1e-12 * max(1e-300, np.max(ke)):
        errors.append("ke_trans is not 0.5 sum (vx - rate y)^2 + vy^2")
    if h.attrs["triclinic"] and F > 1:
        lag = h["xy_force"][1:] - h["xy"][:-1]
        lag -= lx * np.rint(lag / lx)
        if K == 1 and np.max(np.abs(lag)) > 1e-12 * lx:
            errors.append("xy_force[n] != xy[n-1] (mod lx)")
    # force recomputation for frictionless scenes
    c = scene["contact"]
    if c["mu"] == 0.0:
        worst = worst_lag = 0.0
        fscale = max(1e-300, np.max(np.abs(h["fx"][:])))
        for f in range(F):
            fxL, fyL = h["fx"][f], h["fy"][f]
            half = 0.0 if f == 0 else 0.5 * dt   # setup uses v(0); later steps v(n-1/2)
            vx = h["vx"][f] - half * fxL
            vy = h["vy"][f] - half * fyL
            args = (h["x"][f], h["y"][f], vx, vy, h["diameter"][:], lx, ly)
            fx, fy = frictionless_forces(*args, h["xy_force"][f], rate, c["kn"],
                                         h.attrs["gamma_n_lammps"])
            worst = max(worst, np.max(np.abs(fx - fxL)), np.max(np.abs(fy - fyL)))
            if h.attrs["triclinic"]:
                gx, gy = frictionless_forces(*args, h["xy"][f], rate, c["kn"],
                                             h.attrs["gamma_n_lammps"])
                worst_lag = max(worst_lag, np.max(np.abs(gx - fxL)), np.max(np.abs(gy - fyL)))
            if np.any(h["torque"][f] != 0.0):
                errors.append("frame %d: nonzero torque with mu = 0" % f)
                break
        rel = worst / fscale
        print("  %s: mu=0 force recompute with xy_force: max |df| = %.3g (%.3g of max |f|)"
              % (os.path.basename(path), worst, rel))
        if h.attrs["triclinic"]:
            print("  %s: ... with the frame's own tilt xy instead: max |df| = %.3g"
                  % (os.path.basename(path), worst_lag))
        if rel > 1e-10:
            errors.append("frictionless forces do not match the recomputation (%.3g)" % rel)
    return errors


def main():
    paths = sys.argv[1:] or sorted(glob.glob(os.path.join(REPO, "fixtures", "lammps", "*.h5")))
    if not paths:
        print("no fixtures found")
        return 1
    bad = 0
    for p in paths:
        errs = check(p)
        print("%-4s %s" % ("ok" if not errs else "FAIL", p))
        for e in errs:
            print("     " + e)
        bad += bool(errs)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
