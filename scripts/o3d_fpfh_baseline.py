#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Open3D (Python) baseline for bench/gmf_bench.cpp: the spec §6 pipeline on the same clouds with
the same parameters, stage by stage, on the real 3DMatch redkitchen pair 0-6.

  voxel 0.05 m -> normals (hybrid 0.10 m / 30 nn, oriented towards the origin) -> FPFH (hybrid
  0.25 m / 100 nn) for both clouds -> NN matching of every source keypoint in FPFH space (not
  mutual) -> RANSAC on those correspondences, 50k iterations (confidence 1, so all of them run).

FPFH rows are L2-normalised (numpy, counted in the FPFH stage) as spec §6 and gmf do. Open3D
0.16's Python API has no batch feature matcher, so matching is a KDTreeFlann over the target
features queried once per source keypoint, the usual way with this API.

Needs Debian's python3-open3d (`apt-get install -y --no-install-recommends python3-open3d`) and
the Debian interpreter /usr/bin/python3 (the pyenv python3 has no open3d). Set OMP_NUM_THREADS to
fix the thread count (bench/run_side_by_side.sh uses 2 for both sides).

Prints the median time of each stage in ms, or with --json one JSON object holding every repeat.
"""
import argparse
import json
import os
import statistics
import sys
import time

import numpy as np
import open3d as o3d

PAIR = "data/real/3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6"
VOXEL, NORMAL_R, NORMAL_NN, FEATURE_R, FEATURE_NN = 0.05, 0.10, 30, 0.25, 100
STAGES = ["voxel", "normals", "fpfh", "features", "match", "features_match", "ransac50k"]


def default_shared():
    env = os.environ.get("GMF_SHARED_DIR")
    if env:
        return env
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared")


def ms(t0, t1):
    return (t1 - t0) * 1e3


def one_run(src_raw, tgt_raw, with_ransac):
    reg = o3d.pipelines.registration
    t = {"voxel": 0.0, "normals": 0.0, "fpfh": 0.0}
    kps = []
    for raw in (src_raw, tgt_raw):
        t0 = time.perf_counter()
        kp = raw.voxel_down_sample(VOXEL)
        t1 = time.perf_counter()
        kp.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(NORMAL_R, NORMAL_NN))
        kp.orient_normals_towards_camera_location(np.zeros(3))
        t2 = time.perf_counter()
        f = reg.compute_fpfh_feature(kp, o3d.geometry.KDTreeSearchParamHybrid(FEATURE_R, FEATURE_NN))
        data = np.asarray(f.data)
        norm = np.linalg.norm(data, axis=0)
        f.data = data / np.where(norm > 0, norm, 1.0)
        t3 = time.perf_counter()
        t["voxel"] += ms(t0, t1)
        t["normals"] += ms(t1, t2)
        t["fpfh"] += ms(t2, t3)
        kps.append((kp, f))
    t["features"] = t["voxel"] + t["normals"] + t["fpfh"]

    (src_kp, src_f), (tgt_kp, tgt_f) = kps
    t0 = time.perf_counter()
    tree = o3d.geometry.KDTreeFlann(tgt_f)
    src_data = src_f.data
    nn = np.empty(src_data.shape[1], dtype=np.int64)
    for i in range(src_data.shape[1]):
        _, idx, _ = tree.search_knn_vector_xd(src_data[:, i], 1)
        nn[i] = idx[0]
    corr = np.stack([np.arange(len(nn)), nn], axis=1).astype(np.int32)
    t["match"] = ms(t0, time.perf_counter())
    t["features_match"] = t["features"] + t["match"]

    if with_ransac:
        t0 = time.perf_counter()
        reg.registration_ransac_based_on_correspondence(
            src_kp, tgt_kp, o3d.utility.Vector2iVector(corr), 0.10,
            reg.TransformationEstimationPointToPoint(False), 3,
            [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9)],
            reg.RANSACConvergenceCriteria(50000, 1.0))
        t["ransac50k"] = ms(t0, time.perf_counter())
    info = {"keypoints": [len(src_kp.points), len(tgt_kp.points)], "correspondences": len(nn)}
    return t, info


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--shared", default=default_shared(), help="folder holding data/real")
    ap.add_argument("--repeat", type=int, default=5, help="timed runs (after one warm-up run)")
    ap.add_argument("--no-ransac", action="store_true", help="skip the RANSAC stage")
    ap.add_argument("--json", action="store_true", help="print every repeat as JSON")
    args = ap.parse_args()

    pair = os.path.join(args.shared, PAIR)
    paths = [os.path.join(pair, f) for f in ("cloud_bin_6.ply", "cloud_bin_0.ply")]
    for p in paths:
        if not os.path.exists(p):
            sys.exit(f"o3d_fpfh_baseline.py: {p}: not found (pass --shared or set GMF_SHARED_DIR)")
    src_raw, tgt_raw = (o3d.io.read_point_cloud(p) for p in paths)
    if len(src_raw.points) == 0 or len(tgt_raw.points) == 0:
        sys.exit(f"o3d_fpfh_baseline.py: {pair}: a cloud read as empty")

    one_run(src_raw, tgt_raw, False)  # warm-up: page cache, OpenMP thread pool
    runs = []
    for _ in range(args.repeat):
        t, info = one_run(src_raw, tgt_raw, not args.no_ransac)
        runs.append(t)
    threads = os.environ.get("OMP_NUM_THREADS", "unset")
    if args.json:
        print(json.dumps({"open3d": o3d.__version__, "omp_num_threads": threads, "info": info,
                          "runs": runs}))
        return
    print(f"Open3D {o3d.__version__} (Python), OMP_NUM_THREADS={threads}, keypoints "
          f"{info['keypoints'][0]} / {info['keypoints'][1]}, {args.repeat} runs, median ms:")
    for s in STAGES:
        vals = [r[s] for r in runs if s in r]
        if vals:
            print(f"  {s:15s} {statistics.median(vals):9.1f}")


if __name__ == "__main__":
    main()
