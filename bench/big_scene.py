#!/usr/bin/python3
"""Writes a large test scene for the scale measurements (docs/performance.md "Scale"): a bumpy
sphere of radius ~1 m as a latitude-longitude grid of NLAT bands and NLON sectors,
2 * NLON * (NLAT - 1) triangles (the two polar bands are triangle fans onto one pole vertex each),
as a binary little-endian PLY with per-vertex colour (read by synthgen through assimp).

usage: big_scene.py OUT.ply [NLAT] [NLON]     (default 1600 x 1600: 5,116,800 triangles)
"""
import sys

import numpy as np


def main():
    out = sys.argv[1]
    nlat = int(sys.argv[2]) if len(sys.argv) > 2 else 1600
    nlon = int(sys.argv[3]) if len(sys.argv) > 3 else 1600
    # Interior rings 1..nlat-1 (nlon vertices each) plus the two poles.
    theta = np.linspace(0.0, np.pi, nlat + 1)[1:-1]
    phi = np.linspace(0.0, 2.0 * np.pi, nlon, endpoint=False)
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    r = 1.0 + 0.04 * np.sin(9 * th) * np.cos(7 * ph) + 0.01 * np.sin(41 * th + 3 * ph)
    ring = np.stack([r * np.sin(th) * np.cos(ph), r * np.sin(th) * np.sin(ph), r * np.cos(th)], axis=-1).reshape(-1, 3)
    verts = np.vstack([[0.0, 0.0, 1.0], ring, [0.0, 0.0, -1.0]]).astype(np.float32)
    north, south = 0, len(verts) - 1
    idx = 1 + np.arange((nlat - 1) * nlon).reshape(nlat - 1, nlon)
    nxt = np.roll(idx, -1, axis=1)
    faces = [np.stack([np.full(nlon, north), idx[0], nxt[0]], axis=1)]
    a, b, c, d = idx[:-1], nxt[:-1], idx[1:], nxt[1:]
    faces.append(np.stack([a, c, b], axis=-1).reshape(-1, 3))
    faces.append(np.stack([b, c, d], axis=-1).reshape(-1, 3))
    faces.append(np.stack([np.full(nlon, south), nxt[-1], idx[-1]], axis=1))
    faces = np.vstack(faces).astype(np.int32)
    # A colour pattern so that colour-using methods and the colour buffers have texture.
    u = np.concatenate([[0.0], (ph / (2 * np.pi)).reshape(-1), [0.0]])
    v = np.concatenate([[0.0], (th / np.pi).reshape(-1), [1.0]])
    checker = ((np.floor(u * 64) + np.floor(v * 32)) % 2).astype(np.float32)
    rgb = np.stack([0.3 + 0.6 * checker, 0.4 + 0.4 * v, 0.8 - 0.5 * checker], axis=1)
    colors = (255 * rgb).astype(np.uint8)

    vtype = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("r", "u1"), ("g", "u1"), ("b", "u1")])
    vdata = np.empty(len(verts), dtype=vtype)
    vdata["x"], vdata["y"], vdata["z"] = verts[:, 0], verts[:, 1], verts[:, 2]
    vdata["r"], vdata["g"], vdata["b"] = colors[:, 0], colors[:, 1], colors[:, 2]
    ftype = np.dtype([("n", "u1"), ("i", "<i4", (3,))])
    fdata = np.empty(len(faces), dtype=ftype)
    fdata["n"] = 3
    fdata["i"] = faces
    header = (f"ply\nformat binary_little_endian 1.0\ncomment synthreg bench/big_scene.py {nlat}x{nlon}\n"
              f"element vertex {len(verts)}\nproperty float x\nproperty float y\nproperty float z\n"
              "property uchar red\nproperty uchar green\nproperty uchar blue\n"
              f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n")
    with open(out, "wb") as f:
        f.write(header.encode("ascii"))
        f.write(vdata.tobytes())
        f.write(fdata.tobytes())
    print(f"{out}: {len(verts)} vertices, {len(faces)} triangles", file=sys.stderr)


if __name__ == "__main__":
    main()
