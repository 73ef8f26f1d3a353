"""Two coupled runs' histories, dataset by dataset: the same run, or where they part.

A restructuring of the code must not change what a run computes. Run a reference scene (the
coupled laminar scene, the demo) with the code before and after, then::

    python benchmarks/compare_histories.py BEFORE/history.h5 AFTER/history.h5

Every dataset of the two ``history.h5`` files is compared exactly (NaN equal to NaN), except
the wall-clock timings; the script prints each that differs and the count, and exits with 1 when
any differs or one file has a dataset the other lacks.
"""

from __future__ import annotations

import argparse
import sys

import h5py
import numpy as np

#: datasets that hold wall-clock times, which differ from run to run
TIMINGS = ("timing", "wall")


def datasets(group: h5py.Group, prefix: str = "") -> dict[str, h5py.Dataset]:
    """Every dataset under ``group``, by its path."""
    out = {}
    for name, item in group.items():
        if isinstance(item, h5py.Dataset):
            out[prefix + name] = item
        else:
            out.update(datasets(item, f"{prefix}{name}/"))
    return out


def differences(before: str, after: str) -> tuple[int, list[str]]:
    """(datasets compared, what differs) between two history files."""
    found = []
    with h5py.File(before) as a, h5py.File(after) as b:
        da, db = datasets(a), datasets(b)
        for name in sorted(set(da) ^ set(db)):
            found.append(f"{name}: only in {before if name in da else after}")
        compared = 0
        for name in sorted(set(da) & set(db)):
            if any(t in name for t in TIMINGS):
                continue
            compared += 1
            x, y = da[name][()], db[name][()]
            same = x.shape == y.shape and (
                np.array_equal(x, y, equal_nan=True) if x.dtype.kind in "fc"
                else np.array_equal(x, y))
            if not same:
                found.append(f"{name}: {x.shape} against {y.shape}, values differ")
    return compared, found


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("before")
    ap.add_argument("after")
    args = ap.parse_args(argv)
    compared, found = differences(args.before, args.after)
    for line in found:
        print(line)
    print(f"{compared} datasets compared, {len(found)} differ")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
