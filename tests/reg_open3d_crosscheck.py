#!/usr/bin/env python3
"""Runs one Open3D (python3-open3d 0.16) registration for the cross-check test
tests/test_reg_open3d_crosscheck.cpp, and for bench/open3d_registration.py.

usage: reg_open3d_crosscheck.py SOURCE.ply TARGET.ply INIT.txt METHOD MAX_DIST MAX_ITER OUT.json [--repeat N] [--threads N]

METHOD: icp_p2p | icp_p2l | gicp | color_icp. INIT.txt holds the 4x4 source->target guess (row-major).
GICP: Open3D builds each cloud's covariance from its normals, R diag(eps, 1, 1) R^T with eps = 1e-3
(our covariances_from_normals), when the PLY has normals. Writes {"T": 16 numbers row-major,
"fitness", "inlier_rmse", "seconds" (median over repeats)}.
"""
import json
import os
import sys
import time


def main():
    args = sys.argv[1:]
    repeat, threads = 1, None
    if "--repeat" in args:
        i = args.index("--repeat")
        repeat = int(args[i + 1])
        del args[i:i + 2]
    if "--threads" in args:
        i = args.index("--threads")
        threads = int(args[i + 1])
        del args[i:i + 2]
    if threads is not None:
        os.environ["OMP_NUM_THREADS"] = str(threads)
    import numpy as np
    import open3d as o3d

    src_path, tgt_path, init_path, method, max_dist, max_iter, out_path = args
    reg = o3d.pipelines.registration
    source = o3d.io.read_point_cloud(src_path)
    target = o3d.io.read_point_cloud(tgt_path)
    init = np.loadtxt(init_path).reshape(4, 4)
    max_dist, max_iter = float(max_dist), int(max_iter)
    criteria = reg.ICPConvergenceCriteria(relative_fitness=1e-12, relative_rmse=1e-12, max_iteration=max_iter)

    def run():
        if method == "icp_p2p":
            return reg.registration_icp(source, target, max_dist, init, reg.TransformationEstimationPointToPoint(), criteria)
        if method == "icp_p2l":
            return reg.registration_icp(source, target, max_dist, init, reg.TransformationEstimationPointToPlane(), criteria)
        if method == "gicp":
            return reg.registration_generalized_icp(source, target, max_dist, init,
                                                    reg.TransformationEstimationForGeneralizedICP(1e-3), criteria)
        if method == "color_icp":
            return reg.registration_colored_icp(source, target, max_dist, init,
                                                reg.TransformationEstimationForColoredICP(lambda_geometric=0.968), criteria)
        raise SystemExit("unknown method " + method)

    times = []
    result = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - t0)
    times.sort()
    T = np.asarray(result.transformation)
    with open(out_path, "w") as f:
        json.dump({"T": [float(x) for x in T.reshape(-1)], "fitness": result.fitness,
                   "inlier_rmse": result.inlier_rmse, "seconds": times[len(times) // 2]}, f)


if __name__ == "__main__":
    main()
