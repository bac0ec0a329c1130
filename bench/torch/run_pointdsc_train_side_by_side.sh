#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# PointDSC training step (forward + BCE backward + Adam lr 1e-4), gmf with the exact sparse
# attention (PointDSCOptions::sparse_training, the default) and with the dense N×N attention, next
# to the reference-style PyTorch step (scripts/pointdsc_reference_bench.py --train-step), all on
# the parity fixture's recipe, alternating for several rounds so that all see the same load.
# Prints one line per configuration (medians over rounds of per-process medians).
#
#   bench/torch/run_pointdsc_train_side_by_side.sh [BUILD_DIR] [ROUNDS]     (defaults: build, 2)
#
# Environment: REPEAT (3 steps per process after one warm-up), THREADS (2), SHAPES (ours:
# "16x1000,4x500"; the reference runs 16 × 1000 only), CONFIGS (ours: "pointdsc-bce,
# pointdsc-bce-dense-attention"; add pointdsc,pointdsc-dense-attention for the trainer's BCE + SM
# step). As run_pointdsc_side_by_side.sh: glibc told
# to keep freed memory, OMP_WAIT_POLICY=passive unless set; needs /usr/bin/python3 with
# python3-torch.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
rounds="${2:-2}"
# shellcheck source=bench/torch/side_by_side_env.sh
source "$root/bench/torch/side_by_side_env.sh" "${1:-$root/build}"
shapes="${SHAPES:-16x1000,4x500}"
configs="${CONFIGS:-pointdsc-bce,pointdsc-bce-dense-attention}"
for ((r = 0; r < rounds; ++r)); do
    echo "round $((r + 1))/$rounds: load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
    "$bench" --table --json --threads="$threads" --models= --sizes= \
        --train="$configs" --train-shapes="$shapes" \
        --repetitions="$repeat" >"$out/ours_$r.json"
    # The script's train-step child alone (its --sizes cannot be empty).
    /usr/bin/python3 "$root/scripts/pointdsc_reference_bench.py" --child-train \
        --threads "$threads" --repeat "$repeat" >"$out/ref_$r.json"
done

/usr/bin/python3 - "$out" "$threads" <<'PY'
import glob, json, os, statistics, sys
out, threads = sys.argv[1], sys.argv[2]
runs = {}
for f in sorted(glob.glob(os.path.join(out, "*_*.json"))):
    side = os.path.basename(f).split("_")[0]
    for line in open(f):
        row = json.loads(line)
        if row.get("config") != "train_step" or (row.get("median_ms") or -1) < 0:
            continue
        name = row.get("model", "reference") if side == "ours" else "reference (PyTorch)"
        runs.setdefault((name, row["batch"], row["n"]), []).append(row)
med = lambda rows, k: statistics.median(r[k] for r in rows)
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
print(f"machine: {cpu}, {os.cpu_count()} CPUs, {threads} threads; load after {open('/proc/loadavg').read().split()[:3]}")
ref = runs.get(("reference (PyTorch)", 16, 1000))
ref_ms = med(ref, "median_ms") if ref else None
print("| step | batch × N | ms / step (wall) | CPU ms | steps / hour | vs reference | β density | peak RSS MiB | rounds |")
print("|---|---|---|---|---|---|---|---|---|")
for (name, b, n), rows in sorted(runs.items(), key=lambda kv: (-kv[0][1] * kv[0][2], kv[0][0])):
    ms = med(rows, "median_ms")
    vs = f"{ref_ms / ms:.2f}×" if ref_ms and (b, n) == (16, 1000) else "—"
    dens = f"{med(rows, 'beta_density'):.4f}" if "beta_density" in rows[0] else "—"
    print(f"| {name} | {b} × {n} | {ms:.0f} | {med(rows, 'cpu_ms'):.0f} | {3.6e6 / ms:.0f} | {vs} | {dens} | "
          f"{med(rows, 'peak_rss_MiB'):.0f} | {len(rows)} |")
PY
