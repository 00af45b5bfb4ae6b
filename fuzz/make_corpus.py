#!/usr/bin/env python3
"""Writes the seed corpora fuzz/corpus/<target>/ from small real files (docs/fuzzing.md).

Usage: fuzz/make_corpus.py SYNTHGEN REGRUN
Renders two tiny datasets with synthgen (a 32x24 image dataset and a VLP-16 scan dataset), runs
regrun once, and cuts what they write down to a few rows, views or points, so that every seed is a
file our own tools wrote (or, for the outside formats, a file in the format regeval documents).
glTF seeds are a triangle and a textured quad written here, as .gltf (data URIs) and .glb; OBJ
seeds come from tests/data/scenes and Debian's assimp-testmodels when installed.
"""
import base64, json, os, shutil, struct, subprocess, sys, tempfile

root = os.path.dirname(os.path.abspath(__file__))
corpus = os.path.join(root, "corpus")


def put(target, name, data):
    d = os.path.join(corpus, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def lines(path, keep):
    with open(path) as f:
        text = f.read().splitlines(keepends=True)
    return "".join(text[:keep])


def cut_ply(path, count):
    """A binary PLY with only the first `count` vertices (the header's count rewritten)."""
    data = open(path, "rb").read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode()
    out, stride, n = [], 0, 0
    sizes = {"float": 4, "uchar": 1, "ushort": 2, "double": 8}
    for line in header.splitlines():
        if line.startswith("element vertex"):
            n = int(line.split()[2])
            line = "element vertex %d" % min(count, n)
        elif line.startswith("property"):
            stride += sizes[line.split()[1]]
        out.append(line)
    return ("\n".join(out) + "\n").encode() + data[end:end + stride * min(count, n)]


def main():
    synthgen, regrun = sys.argv[1], sys.argv[2]
    tmp = tempfile.mkdtemp()
    try:
        img, scan, res = (os.path.join(tmp, d) for d in ("img", "scan", "res"))
        subprocess.check_call([synthgen, "--views", "6", "--width", "32", "--height", "24", "--min-overlap", "0.1",
                               "-j1", "-q", "-o", img])
        subprocess.check_call([synthgen, "--views", "2", "--sensor", "vlp16", "-j1", "-q", "-o", scan])
        subprocess.check_call([regrun, img, "--methods", "icp_p2p", "-j1", "-o", res], stdout=subprocess.DEVNULL)

        for name, src in (("images.json", img), ("scan.json", scan)):
            m = json.load(open(os.path.join(src, "dataset.json")))
            m["views"] = m["views"][:2]
            put("dataset_json", name, json.dumps(m, indent=1))
        tum = lines(os.path.join(img, "groundtruth.txt"), 5)
        log = lines(os.path.join(img, "trajectory.log"), 10)
        put("pose_tum", "groundtruth.txt", tum)
        put("pose_log", "trajectory.log", log)
        put("rig_file", "tum", b"\x00" + tum.encode())
        put("rig_file", "log", b"\x01" + log.encode())
        put("trajectory", "tum.txt", tum)
        kitti = []
        with open(os.path.join(img, "trajectory.log")) as f:
            rows = [l.split() for l in f if l.strip()]
        for k in range(0, min(len(rows), 15), 5):
            kitti.append(" ".join(rows[k + 1] + rows[k + 2] + rows[k + 3]))
        put("trajectory", "kitti.txt", "\n".join(kitti) + "\n")

        put("estimates_csv", "estimates.csv", lines(os.path.join(res, "icp_p2p", "estimates.csv"), 6))
        put("problems_csv", "problems.csv", lines(os.path.join(img, "problems.csv"), 8))
        put("pairs_csv", "pairs.csv", lines(os.path.join(img, "pairs.csv"), 6))
        pairs = [l.strip().split(",") for l in open(os.path.join(img, "pairs.csv")) if l[0].isdigit()][:3]
        log3 = "".join("%s %s 6\n" % (p[1], p[0]) + "\n".join(" ".join(p[3 + 4 * r:7 + 4 * r]) for r in range(3)) +
                       "\n0 0 0 1\n" for p in pairs)
        put("pairwise_log", "registration.log", log3)
        fontana = "# fontana\nid;initial_error;final_error;transformation;status_code\n"
        fontana += "0;1;0;1  0  0  0.1  0  1  0  0  0  0  1  0  0  0  0  1;ok\n"
        fontana += "1;0.5;0.2;1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1;OOM\n"
        fontana += "2;0.5;0.2;1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1;runtime_error\n"
        put("fontana_results", "room_local_result.txt", fontana)

        put("ply", "cloud_binary.ply", cut_ply(os.path.join(img, "cloud", "000000.ply"), 16))
        put("ply", "cloud_ascii.ply", "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\nproperty double y\n"
            "property double z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty uchar red\n"
            "property uchar green\nproperty uchar blue\nelement face 0\nproperty list uchar int vertex_indices\n"
            "end_header\n0 0 1 0 0 -1 255 0 0\n0.5 0.25 2 0 1 0 0 128 255\n")
        put("scan_ply", "vlp16.ply", cut_ply(os.path.join(scan, "scan", "000000.ply"), 16))
    finally:
        shutil.rmtree(tmp)

    # glTF: one triangle (positions, normals, indices) and a textured quad (UVs, a PNG data URI).
    def gltf(positions, indices, uvs=None, png=None):
        pos = struct.pack("<%df" % len(positions), *positions)
        idx = struct.pack("<%dH" % len(indices), *indices)
        idx += b"\0" * (-len(idx) % 4)
        uv = struct.pack("<%df" % len(uvs), *uvs) if uvs else b""
        blob = pos + idx + uv
        n = len(positions) // 3
        views = [{"buffer": 0, "byteOffset": 0, "byteLength": len(pos)},
                 {"buffer": 0, "byteOffset": len(pos), "byteLength": 2 * len(indices)}]
        accessors = [{"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3",
                      "min": [min(positions[i::3]) for i in range(3)], "max": [max(positions[i::3]) for i in range(3)]},
                     {"bufferView": 1, "componentType": 5123, "count": len(indices), "type": "SCALAR"}]
        attributes = {"POSITION": 0}
        doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
               "nodes": [{"mesh": 0, "name": "n", "translation": [0, 0, -1]}],
               "meshes": [{"primitives": [{"attributes": attributes, "indices": 1}]}],
               "bufferViews": views, "accessors": accessors}
        if uvs:
            views.append({"buffer": 0, "byteOffset": len(pos) + len(idx), "byteLength": len(uv)})
            accessors.append({"bufferView": 2, "componentType": 5126, "count": n, "type": "VEC2"})
            attributes["TEXCOORD_0"] = 2
            doc["meshes"][0]["primitives"][0]["material"] = 0
            doc["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "baseColorFactor": [1, 1, 1, 1]}}]
            doc["textures"] = [{"source": 0, "sampler": 0}]
            doc["samplers"] = [{"magFilter": 9728, "wrapS": 33071, "wrapT": 33648}]
            doc["images"] = [{"uri": "data:image/png;base64," + base64.b64encode(png).decode()}]
        text = dict(doc, buffers=[{"byteLength": len(blob),
                                   "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}])
        j = json.dumps(doc | {"buffers": [{"byteLength": len(blob)}]}, separators=(",", ":")).encode()
        j += b" " * (-len(j) % 4)
        b = blob + b"\0" * (-len(blob) % 4)
        glb = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(j) + 8 + len(b))
        glb += struct.pack("<II", len(j), 0x4E4F534A) + j + struct.pack("<II", len(b), 0x004E4942) + b
        return json.dumps(text, indent=1), glb

    tri = gltf([0, 0, 0, 1, 0, 0, 0, 1, 0], [0, 1, 2])
    png = open(os.path.join(root, "..", "tests", "data", "scenes", "corners.png"), "rb").read()
    quad = gltf([0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0], [0, 1, 2, 0, 2, 3], [0, 1, 1, 1, 1, 0, 0, 0], png)
    put("scene_gltf", "triangle.gltf", tri[0])
    put("scene_gltf", "triangle.glb", tri[1])
    put("scene_gltf", "textured_quad.gltf", quad[0])
    put("scene_gltf", "textured_quad.glb", quad[1])

    put("scene_obj", "textured_quad.obj", open(os.path.join(root, "..", "tests", "data", "scenes", "textured_quad.obj")).read())
    for name in ("box.obj", "cube_usemtl.obj", "cube_with_vertexcolors.obj", "concave_polygon.obj"):
        src = os.path.join("/usr/share/assimp/models/OBJ", name)
        if os.path.exists(src):
            put("scene_obj", name, open(src, "rb").read())

    # PLY meshes: a quad in each body format, and assimp's small test models when installed.
    head = ("ply\nformat %s 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
            "property uchar red\nproperty uchar green\nproperty uchar blue\n"
            "element face 1\nproperty list uchar int vertex_indices\nend_header\n")
    quad = [(0, 0, 0, 255, 0, 0), (1, 0, 0, 0, 255, 0), (1, 1, 0, 0, 0, 255), (0, 1, 0, 9, 9, 9)]
    put("scene_ply", "quad_ascii.ply", head % "ascii" + "".join("%g %g %g %d %d %d\n" % v for v in quad) + "4 0 1 2 3\n")
    for fmt, order in (("binary_little_endian", "<"), ("binary_big_endian", ">")):
        body = b"".join(struct.pack(order + "fffBBB", *v) for v in quad) + struct.pack(order + "Biiii", 4, 0, 1, 2, 3)
        put("scene_ply", "quad_%s.ply" % fmt, (head % fmt).encode() + body)
    for name in ("cube.ply", "cube_binary.ply", "cube_uv.ply", "float-color.ply"):
        src = os.path.join("/usr/share/assimp/models/PLY", name)
        if os.path.exists(src):
            put("scene_ply", name, open(src, "rb").read())


if __name__ == "__main__":
    main()
