#!/usr/bin/env python3
"""Independent recomputation of regeval's metrics with numpy/scipy (docs/evaluation.md).

usage: eval_crosscheck.py RESULTS_DIR DATASET_DIR

Reads the dataset (dataset.json, problems.csv, gt/depth/*.exr, depth/*.png), each method's own
files (estimates.csv, trajectory.txt, fused.ply, depth/*.exr) and regeval's report
(per_problem.csv, summary.csv, trajectory.csv, recon.csv, depth.csv), recomputes RRE (scipy
Rotation.as_rotvec), RTE, RMSE, MAE, the Fontana error, quantiles/std, Spearman
(scipy.stats.spearmanr), ATE after SE(3) Umeyama alignment, the fused cloud's accuracy,
completeness, Chamfer and F-score (numpy voxel grid, scipy cKDTree) and the depth metrics, and
checks agreement to 1e-9 (relative). Shares no code with regeval. Prints "crosscheck: ok" and exits 0 on agreement, else lists mismatches.
"""
import csv
import json
import math
import os
import sys

import numpy as np
import OpenImageIO as oiio
from scipy.spatial.transform import Rotation
from scipy.stats import spearmanr

TOL = 1e-9
failures = []
checked = 0


def close(name, ours, ref, floor=1e-12):
    global checked
    checked += 1
    ours, ref = float(ours), float(ref)
    if math.isnan(ours) and math.isnan(ref):
        return
    if not (abs(ours - ref) <= TOL * max(abs(ours), abs(ref)) + floor):
        failures.append(f"{name}: regeval {ours!r} vs oracle {ref!r}")


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def read_image(path):
    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise RuntimeError(f"{path}: cannot open")
    spec = inp.spec()
    fmt = oiio.FLOAT if path.endswith(".exr") else oiio.UINT16
    pixels = inp.read_image(fmt)
    inp.close()
    return np.asarray(pixels).reshape(spec.height, spec.width, spec.nchannels)[:, :, 0]


def main(results, dataset):
    manifest = json.load(open(os.path.join(dataset, "dataset.json")))
    k = manifest["intrinsics"]
    poses = {v["index"]: np.array(v["T_world_camera"], dtype=np.float64).reshape(4, 4) for v in manifest["views"]}
    scale = manifest.get("depth_png", {}).get("scale", 1000.0)
    problems = {int(r["id"]): r for r in read_csv(os.path.join(dataset, "problems.csv"))}

    def exact_depth(view):
        return read_image(os.path.join(dataset, manifest["views"][view]["gt_depth"])).astype(np.float32)

    points_cache = {}

    def source_points(view):  # back-projection with the pixel centre at integer coordinates
        if view not in points_cache:
            z = exact_depth(view).astype(np.float64)
            v, u = np.mgrid[0 : z.shape[0], 0 : z.shape[1]]
            m = z > 0
            p = np.stack([(u[m] - k["cx"]) / k["fx"] * z[m], (v[m] - k["cy"]) / k["fy"] * z[m], z[m]], axis=1)
            points_cache[view] = p
        return points_cache[view]

    def errors(P, G, T):
        a = P @ G[:3, :3].T + G[:3, 3]
        b = P @ T[:3, :3].T + T[:3, 3]
        d = np.linalg.norm(b - a, axis=1)
        c = a.mean(axis=0)
        r = np.linalg.norm(a - c, axis=1)
        eps = 1e-9 * np.linalg.norm(a.max(axis=0) - a.min(axis=0))
        keep = r >= eps
        rre = np.degrees(np.linalg.norm(Rotation.from_matrix(G[:3, :3].T @ T[:3, :3]).as_rotvec()))
        return {"rre_deg": rre, "rte_m": np.linalg.norm(T[:3, 3] - G[:3, 3]), "rmse_m": math.sqrt(np.mean(d * d)),
                "mae_m": np.mean(d), "fontana_err": np.mean(d[keep] / r[keep])}

    per_problem = read_csv(os.path.join(results, "report", "per_problem.csv"))
    methods = sorted({r["method"] for r in per_problem})
    for method in methods:
        est_path = os.path.join(results, method, "estimates.csv")
        if not os.path.exists(est_path):
            continue
        estimates = {int(r["id"]): r for r in read_csv(est_path) if r["id"].isdigit()}
        rows = [r for r in per_problem if r["method"] == method]
        for row in rows:
            pid = int(row["id"])
            p = problems[pid]
            s, t = int(p["source"]), int(p["target"])
            G = np.linalg.inv(poses[t]) @ poses[s]
            T_init = np.vstack([np.array([float(p[f"t{i}"]) for i in range(1, 13)]).reshape(3, 4), [0, 0, 0, 1]])
            P = source_points(s)
            init = errors(P, G, T_init @ G)
            for key, value in init.items():
                close(f"{method} {pid} init_{key}", row[f"init_{key}"], value, 1e-12 if key != "rre_deg" else 1e-7)
            e = estimates.get(pid)
            if e is None or e["status"] != "ok" or row["status"] != "ok":
                continue
            T = np.vstack([np.array([float(e[f"t{r}{c}"]) for r in range(3) for c in range(4)]).reshape(3, 4), [0, 0, 0, 1]])
            for key, value in errors(P, G, T).items():
                close(f"{method} {pid} {key}", row[key], value, 1e-12 if key != "rre_deg" else 1e-7)

    # Statistics of the "all" group against numpy / scipy from per_problem.csv itself.
    summary = read_csv(os.path.join(results, "report", "summary.csv"))
    for g in summary:
        if g["group_by"] != "all":
            continue
        rows = [r for r in per_problem if r["method"] == g["method"] and r["dataset"] == g["dataset"]]
        ok = [r for r in rows if r["status"] == "ok"]
        for metric in ("rre_deg", "rte_m", "rmse_m", "fontana_err"):
            v = np.array([float(r[metric]) for r in rows])
            v = v[np.isfinite(v)]
            if v.size:
                close(f"{g['method']} {metric} median", g[f"{metric}_all_median"], np.quantile(v, 0.5))
                close(f"{g['method']} {metric} q75", g[f"{metric}_all_q75"], np.quantile(v, 0.75))
                close(f"{g['method']} {metric} q95", g[f"{metric}_all_q95"], np.quantile(v, 0.95))
                close(f"{g['method']} {metric} mean", g[f"{metric}_all_mean"], np.mean(v))
                close(f"{g['method']} {metric} std", g[f"{metric}_all_std"], np.std(v))
            for cov in ("init_rot_deg", "overlap_src"):
                x = np.array([float(r[metric]) for r in ok])
                y = np.array([float(r[cov]) for r in ok])
                if len(x) >= 3 and np.ptp(x) > 0 and np.ptp(y) > 0:
                    res = spearmanr(x, y)
                    close(f"{g['method']} rho {metric}~{cov}", g[f"rho_{metric}_vs_{cov}"], res.statistic)
                    close(f"{g['method']} p {metric}~{cov}", g[f"p_{metric}_vs_{cov}"], res.pvalue, 1e-15)

    # ATE after SE(3) Umeyama alignment (Umeyama 1991, eqs. 38-42, written here from the paper).
    def read_tum(path):
        est = {}
        for line in open(path):
            if line.strip() and not line.startswith("#"):
                v = [float(x) for x in line.split()]
                T = np.eye(4)
                T[:3, :3] = Rotation.from_quat(v[4:8]).as_matrix()
                T[:3, 3] = v[1:4]
                est[int(round(v[0]))] = T
        return est

    def umeyama_se3(est):
        views = sorted(est)
        X = np.array([est[i][:3, 3] for i in views]).T
        Y = np.array([poses[i][:3, 3] for i in views]).T
        mx, my = X.mean(axis=1, keepdims=True), Y.mean(axis=1, keepdims=True)
        S = (Y - my) @ (X - mx).T / X.shape[1]
        U, _, Vt = np.linalg.svd(S)
        D = np.eye(3)
        if np.linalg.det(U) * np.linalg.det(Vt) < 0:
            D[2, 2] = -1
        R = U @ D @ Vt
        return R, (my - R @ mx), X, Y, views

    traj_csv = os.path.join(results, "report", "trajectory.csv")
    if os.path.exists(traj_csv):
        for t in read_csv(traj_csv):
            est = read_tum(os.path.join(results, t["method"], t["file"]))
            R, tr, X, Y, views = umeyama_se3(est)
            err = np.linalg.norm(R @ X + tr - Y, axis=0)
            close(f"{t['method']} ate_rmse_m", t["ate_rmse_m"], math.sqrt(np.mean(err**2)))
            close(f"{t['method']} ate_median_m", t["ate_median_m"], np.median(err))
            rot = [np.degrees(np.linalg.norm(Rotation.from_matrix(poses[i][:3, :3].T @ R @ est[i][:3, :3]).as_rotvec())) for i in views]
            close(f"{t['method']} rot_mean_deg", t["rot_mean_deg"], np.mean(rot), 1e-7)

    # Fused cloud vs the exact surface (Tanks and Temples definitions; Open3D's voxel grid).
    def read_ply_xyz(path):
        data = open(path, "rb").read()
        end = data.index(b"end_header\n") + len(b"end_header\n")
        header = data[:end].decode().split("\n")
        n = int(next(h.split()[2] for h in header if h.startswith("element vertex")))
        props = [h.split()[1:] for h in header if h.startswith("property")]
        assert "format binary_little_endian 1.0" in header and props[:3] == [["float", "x"], ["float", "y"], ["float", "z"]], path
        size = {"float": 4, "uchar": 1}
        stride = sum(size[p[0]] for p in props)
        raw = np.frombuffer(data[end : end + n * stride], dtype=np.uint8).reshape(n, stride)
        return raw[:, :12].copy().view("<f4").reshape(n, 3).astype(np.float64)

    def voxel_mean(P, voxel):
        if voxel <= 0:
            return P
        key = np.floor((P - (P.min(axis=0) - 0.5 * voxel)) / voxel).astype(np.int64)
        _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        inverse = inverse.reshape(-1)
        return np.stack([np.bincount(inverse, weights=P[:, c]) for c in range(3)], axis=1) / counts[:, None]

    recon_csv = os.path.join(results, "report", "recon.csv")
    if os.path.exists(recon_csv):
        from scipy.spatial import cKDTree

        truth = np.concatenate([source_points(v) @ poses[v][:3, :3].T + poses[v][:3, 3] for v in sorted(poses)])
        for r in read_csv(recon_csv):
            P = read_ply_xyz(os.path.join(results, r["method"], r["file"]))
            if r["alignment"] == "umeyama_se3":
                R, tr, *_ = umeyama_se3(read_tum(os.path.join(results, r["method"], "trajectory.txt")))
                P = P @ R.T + tr.reshape(3)
            tau, voxel = float(r["tau_m"]), float(r["voxel_m"])
            rec, gt = voxel_mean(P, voxel), voxel_mean(truth, voxel)
            close(f"{r['method']} points_recon", r["points_recon"], len(rec))
            close(f"{r['method']} points_gt", r["points_gt"], len(gt))
            d_rg = cKDTree(gt).query(rec)[0]
            d_gr = cKDTree(rec).query(gt)[0]
            prec, rec_ = np.mean(d_rg < tau), np.mean(d_gr < tau)
            ref = {"accuracy_mean_m": d_rg.mean(), "accuracy_median_m": np.median(d_rg), "completeness_mean_m": d_gr.mean(),
                   "completeness_median_m": np.median(d_gr), "chamfer_l1_m": 0.5 * (d_rg.mean() + d_gr.mean()),
                   "chamfer_l2_m2": np.mean(d_rg**2) + np.mean(d_gr**2), "precision": prec, "recall": rec_,
                   "fscore": 2 * prec * rec_ / (prec + rec_) if prec + rec_ > 0 else 0.0}
            for key, value in ref.items():
                close(f"{r['method']} recon {key}", r[key], value)

    # Depth metrics (monodepth2 / KITTI definitions), per frame.
    depth_csv = os.path.join(results, "report", "depth.csv")
    if os.path.exists(depth_csv):
        for d in read_csv(depth_csv):
            view = int(d["view"])
            g = exact_depth(view).astype(np.float64)
            if d["which"] == "refined":
                pred = read_image(os.path.join(results, d["method"], "depth", f"{view:06d}.exr")).astype(np.float32).astype(np.float64)
            else:
                raw = read_image(os.path.join(dataset, manifest["views"][view]["depth"])).astype(np.float64)
                pred = (raw / scale).astype(np.float32).astype(np.float64)
            gv = (g > 0) & (g >= 0.1) & (g <= 100.0)
            m = gv & np.isfinite(pred) & (pred > 0)
            gg, pp = g[m], pred[m]
            ratio = np.maximum(pp / gg, gg / pp)
            lg = np.log(pp) - np.log(gg)
            ref = {"coverage": m.sum() / gv.sum(), "abs_rel": np.mean(np.abs(pp - gg) / gg), "sq_rel": np.mean((pp - gg) ** 2 / gg),
                   "sq_rel_kitti": np.mean((pp - gg) ** 2 / gg**2), "rmse": math.sqrt(np.mean((pp - gg) ** 2)),
                   "rmse_log": math.sqrt(np.mean(lg**2)), "silog": math.sqrt(max(0.0, np.mean(lg**2) - np.mean(lg) ** 2)),
                   "irmse": math.sqrt(np.mean((1 / pp - 1 / gg) ** 2)), "imae": np.mean(np.abs(1 / pp - 1 / gg)),
                   "mae": np.mean(np.abs(pp - gg)), "delta1": np.mean(ratio < 1.25), "delta2": np.mean(ratio < 1.25**2),
                   "delta3": np.mean(ratio < 1.25**3)}
            for key, value in ref.items():
                close(f"{d['method']} depth {view} {d['which']} {key}", d[key], value)

    if failures:
        print(f"crosscheck: {len(failures)} of {checked} values disagree")
        for f in failures[:40]:
            print("  " + f)
        return 1
    print(f"crosscheck: ok ({checked} values agree to {TOL:g} relative)")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))
