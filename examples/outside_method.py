#!/usr/bin/python3
"""Run an outside registration method on a SynthReg dataset and write its outputs in a form
`regeval` scores (docs/outside_methods.md).

    outside_method.py DATASET RESULTS [--name NAME] [--problems 0,3-7] [--voxel 0.05] [--log]

The "outside method" here is Open3D's own Python FPFH + RANSAC (python3-open3d 0.16), standing
in for a learned method such as DGR or FMR whose trained weights cannot be had here: like them it
takes two point clouds and returns one 4x4 transform per problem, ignoring the initial guess.
Swap `register()` for your method's call; everything else is the conversion.

Writes RESULTS/NAME/:
  estimates.csv  one row per problem: id,status,runtime_s,t00..t23 (the full source->target
                 transform, row-major 3x4: source-camera coordinates into target-camera ones)
  method.json    name, version, parameters and the dataset (path + SHA-256 of dataset.json)
With --log also RESULTS/NAME_log/NAME.log: the same transforms as a 3DMatch / Redwood
registration log (a header "target source N", then the 4x4 mapping source into target), the
form 3DMatch-style evaluation scripts write. A .log row applies to every problem of its
(source, target) pair, so it only suits methods that ignore the guess, and it carries no runtime.

Then: regeval RESULTS --dataset DATASET
"""
import argparse
import csv
import hashlib
import json
import sys
import time
from pathlib import Path

import numpy as np
import open3d as o3d


def parse_ids(text):
    """'0,3-7' -> {0, 3, 4, 5, 6, 7}."""
    ids = set()
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        ids.update(range(int(lo), int(hi or lo) + 1))
    return ids


def read_problems(dataset):
    """problems.csv rows (id, source, target, T_init) in file order; '#' lines are comments."""
    path = dataset / "problems.csv"
    with open(path, newline="") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    problems = []
    for r in rows:
        t_init = np.eye(4)
        t_init[:3, :] = np.array([float(r[f"t{k}"]) for k in range(1, 13)]).reshape(3, 4)
        problems.append((int(r["id"]), int(r["source"]), int(r["target"]), t_init))
    return problems


def view_cloud(dataset, view, voxel):
    """The measured cloud of one view (cloud/NNNNNN.ply, camera frame), voxel-downsampled, with
    normals and FPFH features (the Comparative Evaluation thesis's radii relative to the voxel)."""
    cloud = o3d.io.read_point_cloud(str(dataset / "cloud" / f"{view:06d}.ply"))
    if cloud.is_empty():
        raise SystemExit(f"{dataset}/cloud/{view:06d}.ply: no points")
    down = cloud.voxel_down_sample(voxel)
    down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * voxel, max_nn=30))
    down.orient_normals_towards_camera_location(np.zeros(3))
    feature = o3d.pipelines.registration.compute_fpfh_feature(
        down, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * voxel, max_nn=100))
    return down, feature


def register(source, target, voxel, seed):
    """The outside method: source, target -> T (4x4) mapping source into target coordinates."""
    reg = o3d.pipelines.registration
    o3d.utility.random.seed(seed)
    distance = 1.5 * voxel
    result = reg.registration_ransac_based_on_feature_matching(
        source[0], target[0], source[1], target[1], True, distance,
        reg.TransformationEstimationPointToPoint(False), 3,
        [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(distance)],
        reg.RANSACConvergenceCriteria(100000, 0.999))
    return np.asarray(result.transformation)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dataset", type=Path)
    ap.add_argument("results", type=Path)
    ap.add_argument("--name", default="outside_ransac", help="method folder name (default outside_ransac)")
    ap.add_argument("--problems", help="problem ids to run, e.g. 0,3-7 (default: all)")
    ap.add_argument("--voxel", type=float, default=0.05, help="voxel size, m (default 0.05)")
    ap.add_argument("--seed", type=int, default=1, help="RANSAC seed (default 1)")
    ap.add_argument("--log", action="store_true", help="also write the 3DMatch .log form into RESULTS/NAME_log/")
    args = ap.parse_args()

    problems = read_problems(args.dataset)
    if args.problems:
        wanted = parse_ids(args.problems)
        problems = [p for p in problems if p[0] in wanted]
    clouds = {}
    rows, pairs = [], {}
    for pid, s, t, _t_init in problems:
        start = time.perf_counter()
        for v in (s, t):
            if v not in clouds:
                clouds[v] = view_cloud(args.dataset, v, args.voxel)
        # A local method would start from the guess T_init @ T_gt (T_gt from pairs.csv, composed
        # as regrun does); this global one ignores the guess.
        T = register(clouds[s], clouds[t], args.voxel, args.seed + pid)
        runtime = time.perf_counter() - start
        rows.append([pid, "ok", f"{runtime:.6f}"] + [f"{x:.17g}" for x in T[:3, :].reshape(-1)])
        pairs.setdefault((s, t), T)

    out = args.results / args.name
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "estimates.csv", "w", newline="") as f:
        f.write("# estimates: t00..t23 is the row-major 3x4 of the full estimated source->target transform\n")
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["id", "status", "runtime_s"] + [f"t{r}{c}" for r in range(3) for c in range(4)])
        w.writerows(rows)
    digest = hashlib.sha256((args.dataset / "dataset.json").read_bytes()).hexdigest()
    method = {"name": args.name, "version": f"open3d {o3d.__version__}",
              "parameters": {"voxel_size": args.voxel, "seed": args.seed, "fpfh_radius": 5 * args.voxel,
                             "ransac_distance": 1.5 * args.voxel},
              "dataset": {"path": str(args.dataset.resolve()), "sha256": digest}}
    (out / "method.json").write_text(json.dumps(method, indent=2) + "\n")

    if args.log:
        # 3DMatch / Redwood log: a header "i j N" then the 4x4 that maps fragment j into fragment i,
        # so i is our target and j our source (regeval reads it the same way).
        log_dir = args.results / f"{args.name}_log"
        log_dir.mkdir(parents=True, exist_ok=True)
        with open(log_dir / f"{args.name}.log", "w") as f:
            for (s, t), T in sorted(pairs.items()):
                f.write(f"{t}\t{s}\t{len(clouds)}\n")
                for r in range(4):
                    f.write("\t".join(f"{x:.17g}" for x in T[r]) + "\n")
        (log_dir / "method.json").write_text(json.dumps(dict(method, name=f"{args.name}_log"), indent=2) + "\n")
    print(f"{len(rows)} problems -> {out}", file=sys.stderr)


if __name__ == "__main__":
    main()
