#!/usr/bin/env python3
"""Open3D's (python3-open3d 0.16) FPFH of a PLY cloud with normals, for tests/test_reg_global.cpp.

usage: reg_global_open3d.py CLOUD.ply RADIUS MAX_NN OUT.txt

Writes one line per point: its 33 FPFH bins (Open3D's compute_fpfh_feature with
KDTreeSearchParamHybrid(RADIUS, MAX_NN)), %.17g, in point order.
"""
import sys


def main():
    cloud_path, radius, max_nn, out_path = sys.argv[1:]
    import numpy as np
    import open3d as o3d

    cloud = o3d.io.read_point_cloud(cloud_path)
    if not cloud.has_normals():
        raise SystemExit(cloud_path + ": no normals")
    feature = o3d.pipelines.registration.compute_fpfh_feature(
        cloud, o3d.geometry.KDTreeSearchParamHybrid(radius=float(radius), max_nn=int(max_nn)))
    np.savetxt(out_path, np.asarray(feature.data).T, fmt="%.17g")


if __name__ == "__main__":
    main()
