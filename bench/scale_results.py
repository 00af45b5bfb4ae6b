#!/usr/bin/python3
"""A results folder for every problem of a dataset, for timing regeval at scale
(docs/performance.md "Scale"; bench/scale_study.sh).

usage: scale_results.py DATASET RESULTS/METHOD [SEED]

Writes estimates.csv and method.json: each problem's estimate is the exact T_gt (pairs.csv)
perturbed by a random rotation of up to 2 degrees and a translation of up to 5 cm, so regeval
has a spread of errors to score and bin. Not a registration method: a load generator.
"""
import csv
import hashlib
import json
import sys
from pathlib import Path

import numpy as np


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def main():
    dataset, out = Path(sys.argv[1]), Path(sys.argv[2])
    rng = np.random.default_rng(int(sys.argv[3]) if len(sys.argv) > 3 else 1)
    gt = {}
    for r in rows(dataset / "pairs.csv"):
        T = np.eye(4)
        T[:3, :] = np.array([float(r[f"t{i}{j}"]) for i in range(3) for j in range(4)]).reshape(3, 4)
        gt[(int(r["source"]), int(r["target"]))] = T
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "estimates.csv", "w", newline="") as f:
        f.write("# estimates: t00..t23 is the row-major 3x4 of the full estimated source->target transform\n")
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["id", "status", "runtime_s"] + [f"t{i}{j}" for i in range(3) for j in range(4)])
        for p in rows(dataset / "problems.csv"):
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            angle = np.radians(rng.uniform(0.0, 2.0))
            K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
            E = np.eye(4)
            E[:3, :3] = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
            E[:3, 3] = rng.uniform(-0.05, 0.05, size=3)
            T = E @ gt[(int(p["source"]), int(p["target"]))]
            w.writerow([p["id"], "ok", "0"] + [f"{x:.17g}" for x in T[:3, :].reshape(-1)])
    digest = hashlib.sha256((dataset / "dataset.json").read_bytes()).hexdigest()
    method = {"name": out.name, "version": "bench/scale_results.py", "parameters": {},
              "dataset": {"path": str(dataset.resolve()), "sha256": digest}}
    (out / "method.json").write_text(json.dumps(method, indent=2) + "\n")


if __name__ == "__main__":
    main()
