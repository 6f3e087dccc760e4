"""Scene I/O and LAMMPS input generation shared by driver.py and bench.py.

Standard library only (bench.py may run under any python3; only driver.py needs the venv).
The scene format is described in reference/SCENES.md.
"""

import json
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)

# Neighbour skin (LAMMPS `neighbor SKIN bin`). REFERENCE.md's timings use 0.2.
DEFAULT_SKIN = 0.2

PARTICLE_KEYS = ("id", "x", "y", "vx", "vy", "omega", "diameter")
CONTACT_KEYS = ("kn", "kt", "gamma_n", "gamma_t", "mu")


def venv_dir():
    """The reference virtual environment: $FRICJAM_VENV, default <repo>/reference/.venv."""
    return os.path.abspath(os.environ.get("FRICJAM_VENV", os.path.join(HERE, ".venv")))


def venv_env():
    """os.environ plus LD_LIBRARY_PATH=<venv>/lib (libmpi.so.12 of the mpich wheel)."""
    env = dict(os.environ)
    lib = os.path.join(venv_dir(), "lib")
    env["LD_LIBRARY_PATH"] = lib + (":" + env["LD_LIBRARY_PATH"] if env.get("LD_LIBRARY_PATH") else "")
    return env


def lmp_executable():
    """<venv>/lib/pythonX.Y/site-packages/lammps/lmp (the wheel's binary)."""
    lib = os.path.join(venv_dir(), "lib")
    for name in sorted(os.listdir(lib)):
        cand = os.path.join(lib, name, "site-packages", "lammps", "lmp")
        if name.startswith("python") and os.path.exists(cand):
            return cand
    raise FileNotFoundError("no lammps/lmp under %s (run reference/setup_venv.sh)" % lib)


class SceneError(ValueError):
    pass


def load_scene(path):
    """Read and validate a scene JSON file. Returns (scene dict, raw text)."""
    with open(path) as fh:
        text = fh.read()
    scene = json.loads(text)
    validate_scene(scene)
    return scene, text


def validate_scene(s):
    for k in ("name", "box", "shear_rate", "initial_strain", "contact", "dt", "steps",
              "output_every", "particles"):
        if k not in s:
            raise SceneError("scene lacks key %r" % k)
    lx, ly = float(s["box"]["lx"]), float(s["box"]["ly"])
    if not (lx > 0 and ly > 0):
        raise SceneError("box lengths must be positive")
    for k in CONTACT_KEYS:
        if k not in s["contact"]:
            raise SceneError("contact lacks %r" % k)
    if not (s["dt"] > 0):
        raise SceneError("dt must be positive")
    if int(s["steps"]) < 0 or int(s["output_every"]) < 1:
        raise SceneError("steps >= 0 and output_every >= 1 required")
    p = s["particles"]
    n = len(p["id"])
    for k in PARTICLE_KEYS:
        if k not in p:
            raise SceneError("particles lack %r" % k)
        if len(p[k]) != n:
            raise SceneError("particles.%s has %d entries, id has %d" % (k, len(p[k]), n))
    if len(set(p["id"])) != n or min(p["id"]) < 1:
        raise SceneError("particle ids must be unique and >= 1 (LAMMPS atom ids)")
    if min(p["diameter"]) <= 0:
        raise SceneError("diameters must be positive")
    for i in range(n):
        if not (0.0 <= p["y"][i] < ly):
            raise SceneError("particle %d: y=%r outside [0, ly)" % (p["id"][i], p["y"][i]))
    if "mass" in p and any(m != 1.0 for m in p["mass"]):
        raise SceneError("all masses must be 1 (the damping conversion assumes m_eff = 1/2)")


def is_sheared(s):
    return float(s["shear_rate"]) != 0.0 or float(s["initial_strain"]) != 0.0


def initial_tilt(s):
    """LAMMPS tilt xy at t=0: initial_strain*ly reduced into [-lx/2, lx/2] (same LE offset
    modulo lx). Unchanged when it is already in range."""
    lx, ly = float(s["box"]["lx"]), float(s["box"]["ly"])
    xy = float(s["initial_strain"]) * ly
    if abs(xy) > 0.5 * lx:
        xy -= lx * round(xy / lx)
    return xy


def lammps_gammas(s):
    """gran/hooke/history multiplies gamma_n and gamma_t by m_eff = m_i m_j/(m_i+m_j); all
    masses are 1, so m_eff = 1/2 and gamma_lammps = 2 gamma_phys (checked: head-on contact
    time pi and e_n ~ exp(-pi) with gamma_phys = 1)."""
    c = s["contact"]
    return 2.0 * float(c["gamma_n"]), 2.0 * float(c["gamma_t"])


def write_data_file(s, path):
    """LAMMPS data file (atom_style sphere) with the scene's particles, doubles written with
    repr() (round-trip exact). Density column 1.0; the driver sets mass 1 afterwards."""
    lx, ly = float(s["box"]["lx"]), float(s["box"]["ly"])
    p = s["particles"]
    n = len(p["id"])
    r = repr
    out = ["fricjam scene %s" % s["name"], "", "%d atoms" % n, "1 atom types", "",
           "0.0 %s xlo xhi" % r(lx), "0.0 %s ylo yhi" % r(ly), "-0.5 0.5 zlo zhi"]
    if is_sheared(s):
        out.append("%s 0.0 0.0 xy xz yz" % r(initial_tilt(s)))
    out += ["", "Atoms # sphere", ""]
    for i in range(n):
        out.append("%d 1 %s 1.0 %s %s 0.0" % (p["id"][i], r(float(p["diameter"][i])),
                                              r(float(p["x"][i])), r(float(p["y"][i]))))
    out += ["", "Velocities", ""]
    for i in range(n):
        out.append("%d %s %s 0.0 0.0 0.0 %s" % (p["id"][i], r(float(p["vx"][i])),
                                                r(float(p["vy"][i])), r(float(p["omega"][i]))))
    with open(path, "w") as fh:
        fh.write("\n".join(out) + "\n")


def setup_commands(s, data_path, skin=DEFAULT_SKIN, shear_rate=None):
    """LAMMPS commands up to (not including) output and run. Defines computes
    tdef (temp/deform, or temp when unsheared), pke/ppair/ptot (pressure ke/pair/all)."""
    c = s["contact"]
    gn, gt = lammps_gammas(s)
    rate = float(s["shear_rate"]) if shear_rate is None else float(shear_rate)
    r = repr
    cmds = [
        "units lj",
        "dimension 2",
        "atom_style sphere",
        "boundary p p p",
        "comm_modify vel yes",
        "atom_modify map array",
        "read_data %s" % data_path,
        # after the diameters: read_data's density column gives a 3D mass (REFERENCE.md)
        "set group all mass 1.0",
        "pair_style gran/hooke/history %s %s %s %s %s 1" % (r(float(c["kn"])), r(float(c["kt"])),
                                                            r(gn), r(gt), r(float(c["mu"]))),
        "pair_coeff * *",
        "neighbor %s bin" % r(float(skin)),
        "neigh_modify delay 0 every 1 check yes",
        "timestep %s" % r(float(s["dt"])),
        "fix integ all nve/sphere disc",
        "fix e2d all enforce2d",
    ]
    if is_sheared(s):
        # defined before any output fix so that its end_of_step (new tilt) runs first
        cmds.append("fix shear all deform 1 xy erate %s remap v flip yes" % r(rate))
        cmds.append("compute tdef all temp/deform")
    else:
        cmds.append("compute tdef all temp")
    cmds += [
        "compute pke all pressure tdef ke",
        "compute ppair all pressure tdef pair",
        "compute ptot all pressure tdef",
        "thermo 0",
    ]
    return cmds


def die(msg):
    sys.stderr.write(msg + "\n")
    sys.exit(2)
