#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Times the spec §6 pipeline on the real redkitchen 0-6 pair with gmf (bench/gmf_bench.cpp) and
# with Open3D's Python API (scripts/o3d_fpfh_baseline.py), alternating the two for several rounds
# so that both see the same machine load, and prints the docs/benchmarks.md table (medians).
#
#   bench/run_side_by_side.sh [BUILD_DIR] [ROUNDS]       (defaults: build, 5)
#
# BUILD_DIR must hold bench/gmf_bench (cmake --build BUILD_DIR --target gmf_bench). Both sides run
# with OMP_NUM_THREADS (default 2). Needs /usr/bin/python3 with python3-open3d.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build}"
rounds="${2:-5}"
bench="$build/bench/gmf_bench"
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-2}"
[[ -x "$bench" ]] || { echo "run_side_by_side.sh: $bench not found (build target gmf_bench)" >&2; exit 1; }
/usr/bin/python3 -c "import open3d" 2>/dev/null ||
    { echo "run_side_by_side.sh: /usr/bin/python3 cannot import open3d (apt-get install python3-open3d)" >&2; exit 1; }

out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
for ((r = 0; r < rounds; ++r)); do
    "$bench" --benchmark_repetitions=3 --benchmark_min_time=0.3 --benchmark_format=json \
        --benchmark_out="$out/gmf_$r.json" --benchmark_out_format=json >/dev/null
    /usr/bin/python3 "$root/scripts/o3d_fpfh_baseline.py" --repeat 3 --json >"$out/o3d_$r.json"
done

/usr/bin/python3 - "$out" "$rounds" "$bench" <<'PY'
import glob, json, os, platform, statistics, sys
out, rounds, bench = sys.argv[1], int(sys.argv[2]), sys.argv[3]
ours = {}
for f in sorted(glob.glob(os.path.join(out, "gmf_*.json"))):
    for b in json.load(open(f))["benchmarks"]:
        if b.get("run_type") == "iteration":
            ours.setdefault(b["run_name"].split("/")[0], []).append(b["real_time"])
theirs = {}
for f in sorted(glob.glob(os.path.join(out, "o3d_*.json"))):
    doc = json.load(open(f))
    for run in doc["runs"]:
        for k, v in run.items():
            theirs.setdefault(k, []).append(v)
rows = [("voxel down-sampling (both clouds)", "BM_Voxel", "voxel"),
        ("normals (both)", "BM_Normals", "normals"),
        ("FPFH (both)", "BM_FPFH", "fpfh"),
        ("voxel + normals + FPFH (both)", "BM_Features", "features"),
        ("NN matching in FPFH space", "BM_Match", "match"),
        ("**features + matching**", "BM_FeaturesAndMatch", "features_match"),
        ("RANSAC, 50k iterations", "BM_Ransac50k", "ransac50k")]
cpu = "unknown CPU"
try:
    for line in open("/proc/cpuinfo"):
        if line.startswith("model name"):
            cpu = line.split(":", 1)[1].strip()
            break
except OSError:
    pass
load = os.getloadavg()[0]
threads = os.environ.get("OMP_NUM_THREADS")
machine = f"{cpu}, {os.cpu_count()} cores, load {load:.1f}"
print(f"machine: {machine}; OMP_NUM_THREADS={threads}; {rounds} rounds of (gmf_bench x3, "
      f"Open3D Python x3); keypoints {doc['info']['keypoints'][0]} / {doc['info']['keypoints'][1]}; "
      f"Open3D {doc['open3d']}")
print("| stage | ours ms | Open3D Python ms | ratio | machine | threads |")
print("|---|---:|---:|---:|---|---:|")
for name, b, k in rows:
    if b in ours and k in theirs:
        a, o = statistics.median(ours[b]), statistics.median(theirs[k])
        print(f"| {name} | {a:.1f} | {o:.1f} | {a / o:.2f} | {machine} | {threads} |")
cpp = [(n, b) for n, b in (("normals", "BM_NormalsOpen3dCpp"), ("FPFH", "BM_FPFHOpen3dCpp")) if b in ours]
if cpp:
    print("Open3D through its C++ API, same run (gmf_bench): " +
          ", ".join(f"{n} {statistics.median(ours[b]):.1f} ms" for n, b in cpp))
PY
