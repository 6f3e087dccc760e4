#!/usr/bin/env python3
"""Compares two fixture files (or folders of them) dataset by dataset, bit for bit.

    reference/env.sh python reference/same_fixtures.py A.h5 B.h5     (or DIR_A DIR_B)

Attributes are compared too, except `command`. Exit status 1 on any difference; prints the
largest absolute difference of each differing dataset.
"""
import glob
import os
import sys

import h5py
import numpy as np


def compare(a, b):
    diffs = []
    with h5py.File(a, "r") as ha, h5py.File(b, "r") as hb:
        if set(ha.keys()) != set(hb.keys()):
            diffs.append("datasets differ: %s" % sorted(set(ha.keys()) ^ set(hb.keys())))
        for k in sorted(set(ha.keys()) & set(hb.keys())):
            x, y = ha[k][()], hb[k][()]
            if x.shape != y.shape:
                diffs.append("%s: shape %s vs %s" % (k, x.shape, y.shape))
            elif not np.array_equal(x, y):
                d = np.max(np.abs(x.astype(float) - y.astype(float)))
                diffs.append("%s: max |diff| %.3g" % (k, d))
        for k in sorted(set(ha.attrs) | set(hb.attrs)):
            if k == "command":
                continue
            if k not in ha.attrs or k not in hb.attrs or ha.attrs[k] != hb.attrs[k]:
                diffs.append("attr %s differs" % k)
    return diffs


def main():
    a, b = sys.argv[1], sys.argv[2]
    if os.path.isdir(a):
        pairs = [(p, os.path.join(b, os.path.basename(p))) for p in sorted(glob.glob(os.path.join(a, "*.h5")))]
    else:
        pairs = [(a, b)]
    bad = 0
    for x, y in pairs:
        d = compare(x, y) if os.path.exists(y) else ["missing %s" % y]
        print("%-6s %s" % ("same" if not d else "DIFFER", os.path.basename(x)))
        for line in d:
            print("       " + line)
        bad += bool(d)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
