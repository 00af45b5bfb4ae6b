#!/usr/bin/python3
"""Read a SynthReg dataset (format v1: a pinhole camera) with Open3D, and optionally check it against itself.

    read_with_open3d.py DATASET            # print what each view holds
    read_with_open3d.py DATASET --check    # also verify that Open3D agrees with our files

For every view this back-projects depth/NNNNNN.png with Open3D into the world frame, reads
cloud/NNNNNN.ply (camera frame) and moves it into the world frame with the camera-to-world
pose. With --check the two clouds must have the same points, pixel by pixel, to < 1 mm (the
PNG is rounded to whole millimetres, the PLY is not), and the poses in trajectory.log,
groundtruth.txt and dataset.json must agree. Exits 1 if any check fails.

Tested with Debian's python3-open3d 0.16. See docs/open3d.md for the conventions.
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np
import open3d as o3d

# Open3D drops depths >= depth_trunc (metres); our PNGs hold up to 65.535 m, so keep them all.
# (The default is 1000 m for create_from_depth_image but only 3 m for RGBDImage.)
DEPTH_TRUNC = 1e6
TOLERANCE_M = 1e-3


def tum_poses(path):
    """groundtruth.txt -> camera-to-world 4x4s. TUM stores qx qy qz qw; Open3D wants w first."""
    rows = np.loadtxt(path, comments="#", ndmin=2)
    poses = []
    for _, tx, ty, tz, qx, qy, qz, qw in rows:
        T = np.eye(4)
        T[:3, :3] = o3d.geometry.get_rotation_matrix_from_quaternion([qw, qx, qy, qz])
        T[:3, 3] = [tx, ty, tz]
        poses.append(T)
    return poses


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--check", action="store_true", help="verify clouds, colours and poses; exit 1 on a mismatch")
    args = parser.parse_args()
    ds = args.dataset

    manifest = json.loads((ds / "dataset.json").read_text())
    if "distortion" in manifest["intrinsics"]:
        # Open3D has no lens model: its back-projection of rgb/ and depth/ would be off by the lens.
        sys.exit(f"{ds}: a camera with lens distortion (format {manifest['format_version']}): Open3D reads the rectified "
                 "undistorted/ images of synthgen --undistort with camera_intrinsic.json, and cloud/ holds the exact "
                 "points (docs/open3d.md); this example reads pinhole datasets")
    depth_scale = manifest["depth_png"]["scale"]  # 1000: millimetres
    intrinsic = o3d.io.read_pinhole_camera_intrinsic(str(ds / "camera_intrinsic.json"))
    # trajectory.log holds camera-to-world matrices; Open3D inverts them on reading, so
    # `extrinsic` is world-to-camera. (Its `intrinsic` is Open3D's PrimeSense default, not ours.)
    trajectory = o3d.io.read_pinhole_camera_trajectory(str(ds / "trajectory.log"))
    tum = tum_poses(ds / "groundtruth.txt")
    views = manifest["views"]

    failures = []
    if args.check and not (len(trajectory.parameters) == len(tum) == len(views)):
        failures.append(f"{len(views)} views but {len(trajectory.parameters)} .log and {len(tum)} TUM poses")
        views = []

    for view in views:
        i, name = view["index"], Path(view["depth"]).stem
        extrinsic = trajectory.parameters[i].extrinsic  # world-to-camera, from trajectory.log
        T_world_camera = np.array(view["T_world_camera"]).reshape(4, 4)  # camera-to-world, from dataset.json

        # Our depth PNG, back-projected by Open3D straight into the world frame.
        depth = o3d.io.read_image(str(ds / view["depth"]))
        from_depth = o3d.geometry.PointCloud.create_from_depth_image(
            depth, intrinsic, extrinsic, depth_scale=depth_scale, depth_trunc=DEPTH_TRUNC)

        # Our PLY (camera frame: x y z, normals, sRGB colours), moved into the world frame
        # with the manifest's pose, so that the comparison also checks the .log's direction.
        cloud = o3d.io.read_point_cloud(str(ds / view["cloud"]))
        cloud.transform(T_world_camera)

        # The same depth with its colour image: an RGBDImage, and a coloured cloud from it.
        color = o3d.io.read_image(str(ds / view["rgb"]))
        rgbd = o3d.geometry.RGBDImage.create_from_color_and_depth(
            color, depth, depth_scale=depth_scale, depth_trunc=DEPTH_TRUNC, convert_rgb_to_intensity=False)
        from_rgbd = o3d.geometry.PointCloud.create_from_rgbd_image(rgbd, intrinsic, extrinsic)

        line = f"view {name}: {len(from_depth.points)} points from depth, {len(cloud.points)} in {view['cloud']}"
        if not args.check:
            print(line)
            continue

        # Both clouds are the valid pixels in raster order, so point k matches point k.
        problems = []
        a, b = np.asarray(from_depth.points), np.asarray(cloud.points)
        if len(a) != len(b) or len(a) != view["points"]:
            problems.append(f"point counts differ (dataset.json says {view['points']})")
        else:
            max_mm = 1000 * np.linalg.norm(a - b, axis=1).max(initial=0.0)
            line += f", max distance {max_mm:.3f} mm"
            if not max_mm < 1000 * TOLERANCE_M:
                problems.append(f"points differ by up to {max_mm:.3f} mm")
            colors_a, colors_b = np.asarray(from_rgbd.colors), np.asarray(cloud.colors)
            if colors_a.shape != colors_b.shape or np.abs(colors_a - colors_b).max(initial=0.0) > 1e-6:
                problems.append("RGB-D colours differ from the PLY colours")
        if np.abs(np.linalg.inv(extrinsic) - T_world_camera).max() > 1e-9:
            problems.append("trajectory.log disagrees with dataset.json")
        if np.abs(tum[i] - T_world_camera).max() > 1e-9:
            problems.append("groundtruth.txt disagrees with dataset.json")

        print(f"{line}: " + ("; ".join(problems) if problems else "OK"))
        failures += [f"view {name}: {p}" for p in problems]

    if args.check:
        print(f"FAILED: {len(failures)} problem(s)" if failures else f"all {len(views)} views agree")
        for f in failures:
            print("  " + f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
