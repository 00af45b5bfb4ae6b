#!/usr/bin/env python3
"""Runtime ratio ours / Open3D for icp_p2p, icp_p2l, gicp and color_icp at 50k and 300k points,
1 and 2 threads, on the same clouds with the same parameters, in one run.

usage: /usr/bin/python3 bench/open3d_registration.py BUILD/bench/bench_registration [--repeat 3]

1. `bench_registration --write-clouds DIR` writes the clouds and the initial guess.
2. Open3D (python3-open3d) runs each method from that guess: max distance 0.05 m, exactly 30
   iterations (relative criteria 0), GICP covariances set from the normals before timing
   (R diag(1e-3, 1, 1) R^T, as ours), OMP_NUM_THREADS = 1 or 2 in a fresh process per setting.
3. bench_registration runs the same problems (Google Benchmark, real time).
Prints one table: milliseconds for both and the ratio ours / Open3D (target <= 0.5).
"""
import json
import os
import subprocess
import sys
import tempfile

O3D_CHILD = r'''
import json, sys, time
import numpy as np
import open3d as o3d
reg = o3d.pipelines.registration
d, n, method, repeat = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
src = o3d.io.read_point_cloud(f"{d}/{n}_source.ply")
tgt = o3d.io.read_point_cloud(f"{d}/{n}_target.ply")
init = np.loadtxt(f"{d}/{n}_init.txt").reshape(4, 4)
if method == "gicp":
    for pc in (src, tgt):
        nrm = np.asarray(pc.normals)
        cov = np.eye(3)[None, :, :] - (1.0 - 1e-3) * nrm[:, :, None] * nrm[:, None, :]
        pc.covariances = o3d.utility.Matrix3dVector(cov)
crit = reg.ICPConvergenceCriteria(relative_fitness=0.0, relative_rmse=0.0, max_iteration=30)
def run():
    if method == "icp_p2p":
        return reg.registration_icp(src, tgt, 0.05, init, reg.TransformationEstimationPointToPoint(), crit)
    if method == "icp_p2l":
        return reg.registration_icp(src, tgt, 0.05, init, reg.TransformationEstimationPointToPlane(), crit)
    if method == "gicp":
        return reg.registration_generalized_icp(src, tgt, 0.05, init, reg.TransformationEstimationForGeneralizedICP(1e-3), crit)
    return reg.registration_colored_icp(src, tgt, 0.05, init, reg.TransformationEstimationForColoredICP(lambda_geometric=0.968), crit)
times = []
for _ in range(repeat):
    t0 = time.perf_counter(); r = run(); times.append(time.perf_counter() - t0)
times.sort()
print(json.dumps({"seconds": times[len(times) // 2], "fitness": r.fitness, "points": len(src.points)}))
'''

METHODS = ["icp_p2p", "icp_p2l", "gicp", "color_icp"]
SIZES = [50000, 300000]
THREADS = [1, 2]


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    bench = sys.argv[1]
    repeat = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 3
    with tempfile.TemporaryDirectory(prefix="synthreg_bench_") as d:
        subprocess.run([bench, "--write-clouds", d], check=True)
        o3d = {}
        for t in THREADS:
            env = dict(os.environ, OMP_NUM_THREADS=str(t))
            for n in SIZES:
                for m in METHODS:
                    out = subprocess.run([sys.executable, "-c", O3D_CHILD, d, str(n), m, str(repeat)], env=env,
                                         check=True, capture_output=True, text=True).stdout
                    o3d[(m, n, t)] = json.loads(out.strip().splitlines()[-1])
        js = subprocess.run([bench, "--benchmark_format=json"], check=True, capture_output=True, text=True).stdout
        ours = {}
        for b in json.loads(js)["benchmarks"]:
            # name: BM_Registration/<method>/n:<n>/threads:<t>/min_time:0.500/real_time
            parts = b["name"].split("/")
            m, n, t = parts[1], int(parts[2].split(":")[1]), int(parts[3].split(":")[1])
            ours[(m, n, t)] = (b["real_time"] / 1e3 if b["time_unit"] == "ms" else b["real_time"] / 1e9, b.get("fitness"))
    print(f"{'method':10} {'points':>7} {'thr':>3} {'ours ms':>9} {'Open3D ms':>10} {'ratio':>6}  fitness ours/O3D")
    for m in METHODS:
        for n in SIZES:
            for t in THREADS:
                a, fa = ours[(m, n, t)]
                b = o3d[(m, n, t)]["seconds"]
                print(f"{m:10} {n:>7} {t:>3} {1e3 * a:9.1f} {1e3 * b:10.1f} {a / b:6.2f}  {fa:.4f}/{o3d[(m, n, t)]['fitness']:.4f}")


if __name__ == "__main__":
    main()
