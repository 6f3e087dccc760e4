#!/usr/bin/env python3
"""Writes the analytic few-body scenes to fixtures/scenes/ (deterministic, idempotent).

    python3 reference/make_scenes.py [OUTDIR]

Collide convention (SPEC.md section 7): disk 1 at the left with velocity (VN, VT), disk 2
touching it on its right at rest, n from disk 2 to disk 1 = -e_x; the tangential contact
velocity is g_t = VT + a1 w1 + a2 w2 (along +y). Many-body scenes come from the Rust engine.
"""
import json
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(HERE), "fixtures", "scenes")

BOX = {"lx": 10.0, "ly": 10.0}
X0, Y0 = 4.0, 5.0
DT = 0.05
VN = 1e-3


def contact(mu):
    return {"kn": 1.0, "kt": 1.0, "gamma_n": 1.0, "gamma_t": 1.0, "mu": mu}


def scene(name, desc, disks, mu, steps):
    """disks: list of (x, y, vx, vy, omega, d)."""
    return {
        "name": name, "description": desc, "box": dict(BOX),
        "shear_rate": 0.0, "initial_strain": 0.0, "contact": contact(mu),
        "dt": DT, "steps": steps, "output_every": 1,
        "particles": {
            "id": list(range(1, len(disks) + 1)),
            "x": [d[0] for d in disks], "y": [d[1] for d in disks],
            "vx": [d[2] for d in disks], "vy": [d[3] for d in disks],
            "omega": [d[4] for d in disks], "diameter": [d[5] for d in disks]},
    }


def pair(name, desc, d1, d2, vt, w1, w2, mu, steps=100, vn=VN):
    a = 0.5 * d1 + 0.5 * d2          # LAMMPS radsum = radius_i + radius_j, radius = d/2
    x2 = X0 + a
    while (x2 - X0) * (x2 - X0) < a * a:  # no overlap at step 0 (contact is r^2 < radsum^2)
        x2 = math.nextafter(x2, math.inf)
    g_t = vt + 0.5 * d1 * w1 + 0.5 * d2 * w2
    desc += " d1=%g d2=%g VN=%g VT=%g w1=%g w2=%g mu=%g (g_t,in = %.6g, g_t/VN = %.6g)." % (
        d1, d2, vn, vt, w1, w2, mu, g_t, g_t / vn)
    return scene(name, desc, [(X0, Y0, vn, vt, w1, d1), (x2, Y0, 0.0, 0.0, w2, d2)], mu, steps)


def all_scenes():
    S = []
    S.append(pair("headon_equal", "Head-on collision of equal disks starting at zero overlap.",
                  1.0, 1.0, 0.0, 0.0, 0.0, 2.0))
    S.append(pair("headon_unequal", "Head-on collision of unequal disks starting at zero overlap.",
                  0.7, 1.0, 0.0, 0.0, 0.0, 2.0))
    S.append(pair("oblique_sliding_equal", "Oblique collision, sliding throughout; the line of "
                  "centres turns by ~0.03 rad, which ends the contact early (~36 steps).",
                  1.0, 1.0, 2e-2, 1e-3, -2e-3, 2.0))
    S.append(pair("oblique_sliding_unequal", "Oblique collision of unequal disks, sliding throughout.",
                  0.7, 1.0, 2e-2, 1e-3, -2e-3, 2.0))
    S.append(pair("oblique_sliding_slow_equal", "Oblique collision sliding throughout at a small "
                  "approach speed, so that the normal stays nearly fixed (closed forms apply).",
                  1.0, 1.0, 1.2e-4, 1e-5, -2e-5, 2.0, vn=1e-5))
    # LAMMPS gran/hooke/history rejects xmu > 1e4 ("Illegal pair_style command"), so the
    # sticking scenes use mu = 1e4, not the 1e6 of SPEC.md's closed-form tests.
    S.append(pair("oblique_sticking_equal", "Oblique collision, sticking (mu = 1e4, the largest "
                  "LAMMPS accepts).", 1.0, 1.0, 1e-3, 1e-3, 2e-3, 1e4))
    S.append(pair("oblique_sticking_unequal", "Oblique collision of unequal disks, sticking "
                  "(mu = 1e4, the largest LAMMPS accepts).", 0.7, 1.0, 1e-3, 1e-3, 2e-3, 1e4))
    S.append(pair("oblique_transition_equal",
                  "Oblique collision between sliding and sticking: sticks, slides in the middle "
                  "of the contact (steps ~23-36), sticks again.",
                  1.0, 1.0, 6e-3, 1e-3, -1e-3, 2.0))
    S.append(pair("oblique_frictionless_equal", "Oblique collision without friction (mu = 0).",
                  1.0, 1.0, 2e-3, 1e-3, -2e-3, 0.0))
    S.append(scene("chain3",
                   "Three equal disks (d = 1) in a line along x, touching at zero overlap; the left "
                   "one approaches at VN = 1e-3 with a spin, the others rest (mu = 2).",
                   [(X0 - 1.0, Y0, VN, 0.0, 1e-3, 1.0), (X0, Y0, 0.0, 0.0, 0.0, 1.0),
                    (X0 + 1.0, Y0, 0.0, 0.0, 0.0, 1.0)], 2.0, 250))
    return S


def main():
    os.makedirs(OUT, exist_ok=True)
    for s in all_scenes():
        path = os.path.join(OUT, s["name"] + ".json")
        text = json.dumps(s, indent=1) + "\n"
        old = open(path).read() if os.path.exists(path) else None
        if old != text:
            with open(path, "w") as fh:
                fh.write(text)
        print(path)


if __name__ == "__main__":
    main()
