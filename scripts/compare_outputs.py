#!/usr/bin/env python3
"""Compares two output folders of scripts/real_outputs.sh number by number.

Text outside numbers must match exactly; each pair of numbers is compared by
relative difference |a - b| / max(|a|, |b|). Prints, per differing file, the
largest relative difference, and exits 1 when text differs or a relative
difference exceeds --tolerance (default 1e-9). For a change that alters only
the last bits of floating point results (another QR, another summation order).

Usage: scripts/compare_outputs.py BEFORE AFTER [--tolerance T]
"""
import os
import re
import sys

NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")


def split(text):
    return NUMBER.split(text), [float(x) for x in NUMBER.findall(text)]


def main():
    args = sys.argv[1:]
    tol = 1e-9
    if "--tolerance" in args:
        i = args.index("--tolerance")
        tol = float(args[i + 1])
        del args[i : i + 2]
    before, after = args
    worst, failed = 0.0, False
    names = sorted(set(os.listdir(before)) | set(os.listdir(after)))
    for name in names:
        pa, pb = os.path.join(before, name), os.path.join(after, name)
        if not (os.path.exists(pa) and os.path.exists(pb)):
            print(f"{name}: only in one folder")
            failed = True
            continue
        ta = open(pa, encoding="utf-8", errors="replace").read()
        tb = open(pb, encoding="utf-8", errors="replace").read()
        if ta == tb:
            continue
        (wa, na), (wb, nb) = split(ta), split(tb)
        if wa != wb or len(na) != len(nb):
            # Other words, or another count of numbers: not a rounding difference.
            print(f"{name}: text differs")
            failed = True
            continue
        rel = max(
            (abs(x - y) / max(abs(x), abs(y)) for x, y in zip(na, nb) if x != y),
            default=0.0,
        )
        worst = max(worst, rel)
        print(f"{name}: numbers differ, largest relative difference {rel:.2e}")
        failed |= rel > tol
    print(f"largest relative difference over all files: {worst:.2e}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
