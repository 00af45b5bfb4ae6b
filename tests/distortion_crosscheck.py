#!/usr/bin/env python3
"""Lens distortion against OpenCV (Debian's python3-opencv), sharing no code with synthgen.

usage: distortion_crosscheck.py DISTORTED_DATASET PINHOLE_DATASET

DISTORTED_DATASET is a synthgen dataset (ideal sensor, --undistort) of a camera with
distortion (brown_conrady or kannala_brandt); PINHOLE_DATASET the same command with
--distortion none (same poses and camera matrix). Checks, per view:
  1. projection: every measured point of cloud/ (camera frame) lands, through OpenCV's
     projectPoints (cv2.fisheye.projectPoints for kannala_brandt) with dataset.json's camera
     matrix and coefficients, on its own pixel within 0.01 px;
  2. rendering: the exact depth of distorted pixel (u, v) equals the pinhole render's exact
     depth along the ray OpenCV's undistortPointsIter (cv2.fisheye.undistortPoints) gives
     (inverse depth interpolated bilinearly inside planar 2x2 cells, where that is exact, and
     seen by the distorted pixel: same exact normal), within 2e-5 m;
  3. --undistort: undistorted/rgb equals initUndistortRectifyMap(K, D, I, K) + remap
     (INTER_LINEAR) of rgb/ within 1 grey level on smooth regions, and undistorted/depth equals
     the INTER_NEAREST remap of depth/ on all but 0.5 % of the pixels.
Prints "distortion crosscheck: ok" and exits 0, else lists what failed and exits 1.
"""
import json
import os
import sys

import cv2
import numpy as np
import OpenImageIO as oiio

failures = []


def check(ok, message):
    if not ok:
        failures.append(message)


def read_ply_points(path):
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    count = int(next(line.split()[2] for line in header if line.startswith("element vertex")))
    dtype = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("nx", "<f4"), ("ny", "<f4"), ("nz", "<f4"),
                      ("r", "u1"), ("g", "u1"), ("b", "u1")])
    v = np.frombuffer(data, dtype=dtype, count=count, offset=end)
    return np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float64)


def read_exr(path):
    image = oiio.ImageInput.open(path)
    pixels = image.read_image(format="float")
    image.close()
    return np.asarray(pixels)[..., 0].astype(np.float64)


def camera(manifest):
    k = manifest["intrinsics"]
    K = np.array(k["camera_matrix"], dtype=np.float64)
    D = np.array(k["distortion"]["coefficients"], dtype=np.float64)
    return K, D, k["distortion"]["model"], k["width"], k["height"]


def project(points, K, D, model):
    zero = np.zeros(3)
    if model == "kannala_brandt":
        uv, _ = cv2.fisheye.projectPoints(points.reshape(-1, 1, 3), zero, zero, K, D)
    else:
        uv, _ = cv2.projectPoints(points.reshape(-1, 1, 3), zero, zero, K, D)
    return uv.reshape(-1, 2)


def undistort(uv, K, D, model):
    """Normalised undistorted coordinates of distorted pixels, OpenCV's own iteration."""
    uv = uv.reshape(-1, 1, 2).astype(np.float64)
    if model == "kannala_brandt":
        xy = cv2.fisheye.undistortPoints(uv, K, D, criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-15))
    else:
        xy = cv2.undistortPointsIter(uv, K, D, None, None, (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-15))
    return xy.reshape(-1, 2)


def check_projection(ds, view, K, D, model, w, h):
    points = read_ply_points(os.path.join(ds, view["cloud"]))
    depth = cv2.imread(os.path.join(ds, view["depth"]), cv2.IMREAD_UNCHANGED)
    vs, us = np.nonzero(depth > 0)  # raster order, as the cloud lists its points
    check(len(us) == len(points), f"view {view['index']}: {len(points)} cloud points for {len(us)} valid pixels")
    if len(us) != len(points) or len(us) == 0:
        return 0.0
    error = np.abs(project(points, K, D, model) - np.stack([us, vs], axis=1)).max()
    check(error < 0.01, f"view {view['index']}: projectPoints puts a point {error:.3g} px from its pixel")
    return error


def check_rendering(ds, pinhole, view, pin_view, K, D, model, w, h):
    z_dist = read_exr(os.path.join(ds, view["gt_depth"]))
    z_pin = read_exr(os.path.join(pinhole, pin_view["gt_depth"]))
    image = oiio.ImageInput.open(os.path.join(pinhole, pin_view["gt_normal"]))
    n_pin = np.asarray(image.read_image(format="float")).astype(np.float64)  # camera-frame normals
    image.close()
    vs, us = np.nonzero(z_dist > 0)
    xy = undistort(np.stack([us, vs], axis=1).astype(np.float64), K, D, model)
    pu = K[0, 0] * xy[:, 0] + K[0, 2]
    pv = K[1, 1] * xy[:, 1] + K[1, 2]
    u0, v0 = np.floor(pu).astype(int), np.floor(pv).astype(int)
    inside = (u0 >= 1) & (v0 >= 1) & (u0 + 2 < w) & (v0 + 2 < h)
    u0, v0, pu, pv, us, vs = u0[inside], v0[inside], pu[inside], pv[inside], us[inside], vs[inside]
    # A planar cell: the 4x4 pinhole pixels around it (a margin of one, so that no occluding edge
    # crosses the cell unseen) have one normal and their points (the pinhole's back-projection)
    # lie on one plane.
    block = [(v0 + dv, u0 + du) for dv in (-1, 0, 1, 2) for du in (-1, 0, 1, 2)]
    depths = np.stack([z_pin[v, u] for v, u in block], axis=1)
    normals = np.stack([n_pin[v, u] for v, u in block], axis=1)  # (pixels, 16, 3)
    points = np.stack([z_pin[v, u][:, None] * np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones(len(u))], axis=1)
                       for v, u in block], axis=1)
    offsets = (points * normals[:, :1, :]).sum(axis=2)
    planar = (depths > 0).all(axis=1) & (np.ptp(normals, axis=1).max(axis=1) < 1e-4) & (np.ptp(offsets, axis=1) < 1e-5)
    corners = np.stack([z_pin[v, u] for v, u in [(v0, u0), (v0, u0 + 1), (v0 + 1, u0), (v0 + 1, u0 + 1)]], axis=1)
    # ... and the distorted pixel sees that surface (its own normal), not an occluding edge crossing the cell.
    image = oiio.ImageInput.open(os.path.join(ds, view["gt_normal"]))
    n_dist = np.asarray(image.read_image(format="float")).astype(np.float64)
    image.close()
    planar &= np.abs(n_dist[vs, us] - normals[:, 0]).max(axis=1) < 1e-4
    a, b = pu - u0, pv - v0
    inv = 1.0 / np.where(corners > 0, corners, 1.0)
    inv_z = (1 - b) * ((1 - a) * inv[:, 0] + a * inv[:, 1]) + b * ((1 - a) * inv[:, 2] + a * inv[:, 3])
    error = np.abs(1.0 / inv_z - z_dist[vs, us])[planar]
    check(planar.sum() > 0.3 * len(us), f"view {view['index']}: only {planar.sum()} of {len(us)} pixels in planar cells")
    worst = error.max() if error.size else float("nan")
    check(worst < 2e-5, f"view {view['index']}: exact depth {worst:.3g} m from the pinhole render along OpenCV's ray")
    return worst


def check_undistorted(ds, view, K, D, model, w, h):
    if model == "kannala_brandt":
        map_x, map_y = cv2.fisheye.initUndistortRectifyMap(K, D, np.eye(3), K, (w, h), cv2.CV_32FC1)
    else:
        map_x, map_y = cv2.initUndistortRectifyMap(K, D, None, K, (w, h), cv2.CV_32FC1)
    rgb = cv2.imread(os.path.join(ds, view["rgb"]), cv2.IMREAD_UNCHANGED)
    ours = cv2.imread(os.path.join(ds, view["undistorted_rgb"]), cv2.IMREAD_UNCHANGED).astype(int)
    ref = cv2.remap(rgb, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0).astype(int)
    # Smooth: the reference's 3x3 neighbourhood spans < 24 grey levels in every channel, and the
    # sample is a pixel clear of the source border.
    kernel = np.ones((3, 3), np.uint8)
    spread = (cv2.dilate(ref.astype(np.uint8), kernel) - cv2.erode(ref.astype(np.uint8), kernel).astype(int)).max(axis=2)
    clear = (map_x > 1) & (map_y > 1) & (map_x < w - 2) & (map_y < h - 2)
    smooth = (spread < 24) & clear
    diff = np.abs(ours - ref).max(axis=2)
    check(smooth.sum() > 0.2 * w * h, f"view {view['index']}: only {smooth.sum()} smooth pixels to compare")
    worst = diff[smooth].max() if smooth.any() else 99
    check(worst <= 1, f"view {view['index']}: undistorted rgb differs from OpenCV's remap by {worst} grey levels")
    depth = cv2.imread(os.path.join(ds, view["depth"]), cv2.IMREAD_UNCHANGED)
    ours_d = cv2.imread(os.path.join(ds, view["undistorted_depth"]), cv2.IMREAD_UNCHANGED)
    ref_d = cv2.remap(depth, map_x, map_y, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    mismatch = float((ours_d != ref_d).mean())
    check(mismatch < 0.005, f"view {view['index']}: undistorted depth differs from OpenCV's nearest remap on {100 * mismatch:.2f} %")
    return worst, mismatch


def main():
    ds, pinhole = sys.argv[1], sys.argv[2]
    m = json.load(open(os.path.join(ds, "dataset.json")))
    p = json.load(open(os.path.join(pinhole, "dataset.json")))
    K, D, model, w, h = camera(m)
    check(p["intrinsics"]["fx"] == K[0, 0] and "distortion" not in p["intrinsics"], "the pinhole twin is not the same camera matrix without distortion")
    for view, pin_view in zip(m["views"], p["views"]):
        check(view["T_world_camera"] == pin_view["T_world_camera"], f"view {view['index']}: the twin's pose differs")
        projection = check_projection(ds, view, K, D, model, w, h)
        rendering = check_rendering(ds, pinhole, view, pin_view, K, D, model, w, h)
        grey, mismatch = check_undistorted(ds, view, K, D, model, w, h)
        print(f"{model} view {view['index']}: projection {projection:.2e} px, depth {rendering:.2e} m, "
              f"undistorted rgb {grey} grey, depth mismatch {100 * mismatch:.3f} %")
    if failures:
        print("\n".join(failures))
        sys.exit(1)
    print("distortion crosscheck: ok")


if __name__ == "__main__":
    main()
