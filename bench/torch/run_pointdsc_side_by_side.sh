#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# PointDSC forward time and peak RSS, gmf (gmf_torch_bench --table, dense and tiled forms)
# next to the reference-style dense PyTorch forward (scripts/pointdsc_reference_bench.py), on the
# same inputs (the parity fixture's recipe at each N) and the same weights, alternating the two
# for several rounds so that both see the same machine load. Prints the docs/benchmarks-models.md
# table (medians over rounds), then the output differences of both forms against the reference's
# outputs at COMPARE_SIZES (gmf_torch_bench --compare on the reference's --save case).
#
#   bench/torch/run_pointdsc_side_by_side.sh [BUILD_DIR] [ROUNDS]     (defaults: build, 3)
#
# Environment: SIZES (ours, tiled; default 1000,5000,20000,50000), DENSE_SIZES (ours, dense;
# 1000,5000), REF_SIZES (reference; "1000 5000"; N = 20000 needs ~8 GB), REPEAT (3 per process),
# THREADS (2), COMPARE_SIZES ("1000 5000"; empty: no comparison). Sizes above 5000 run in the
# first round only. Both sides run with glibc told to keep
# freed memory (MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=68719476736), the setting of the
# reference numbers in issue 3; gmf links tcmalloc, which ignores it. OMP_WAIT_POLICY (default
# passive) applies to both: on a shared machine libgomp's spinning threads get preempted and both
# sides' times then measure the scheduler. Needs /usr/bin/python3 with python3-torch.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
rounds="${2:-3}"
# shellcheck source=bench/torch/side_by_side_env.sh
source "$root/bench/torch/side_by_side_env.sh" "${1:-$root/build}"
sizes="${SIZES:-1000,5000,20000,50000}"
dense_sizes="${DENSE_SIZES:-1000,5000}"
ref_sizes="${REF_SIZES:-1000 5000}"
compare_sizes="${COMPARE_SIZES-1000 5000}"
all_sizes="$(echo "$sizes,${ref_sizes// /,}" | tr ',' '\n' | sort -nu | tr '\n' ' ')"
# shellcheck disable=SC2086
/usr/bin/python3 "$root/scripts/pointdsc_reference_bench.py" --write-inputs "$out/inputs" --sizes $all_sizes
small() { echo "$1" | tr ', ' '\n\n' | awk 'NF && $1 <= 5000' | paste -sd "$2" -; }
for ((r = 0; r < rounds; ++r)); do
    s="$sizes" d="$dense_sizes" rs="$ref_sizes"
    if ((r > 0)); then s="$(small "$sizes" ,)" d="$(small "$dense_sizes" ,)" rs="$(small "$ref_sizes" ' ')"; fi
    echo "round $((r + 1))/$rounds: load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
    GMF_BENCH_INPUTS="$out/inputs" "$bench" --table --json --threads="$threads" --sizes="$s" \
        --models=pointdsc-dense,pointdsc-tiled --train=pointdsc-bce \
        --dense-sizes="$d" --repetitions="$repeat" >"$out/ours_$r.json"
    # shellcheck disable=SC2086
    /usr/bin/python3 "$root/scripts/pointdsc_reference_bench.py" --json --train-step \
        --threads "$threads" --repeat "$repeat" --sizes $rs >"$out/ref_$r.json"
done

/usr/bin/python3 - "$out" "$threads" <<'PY'
import glob, json, os, platform, statistics, sys
out, threads = sys.argv[1], sys.argv[2]
runs = {}
for side in ("ours", "ref"):
    for f in sorted(glob.glob(os.path.join(out, side + "_*.json"))):
        for line in open(f):
            row = json.loads(line)
            if row.get("median_ms", -1) is None or row.get("median_ms", -1) < 0:
                continue
            # ours: the PointDSC forms; its train step is pointdsc-bce (the reference's step)
            if side == "ours" and row.get("config") == "train_step" and row.get("model") != "pointdsc-bce":
                continue
            form = row.get("form", "reference") if side == "ours" else "reference"
            runs.setdefault((row["config"], row["n"], form), []).append(row)
def med(key, field="median_ms"):
    rows = runs.get(key)
    return statistics.median(r[field] for r in rows) if rows else None
def fmt(x, digits=0):
    return "—" if x is None else f"{x:.{digits}f}"
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
print(f"machine: {cpu}, {os.cpu_count()} CPUs, {threads} threads, OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY')}; "
      f"load after the runs {open('/proc/loadavg').read().split()[:3]}")
print("wall ms (process CPU ms in parentheses), medians over rounds of per-process medians")
print("| N | ours dense | ours tiled | reference | ours tiled peak RSS MiB | ours dense peak RSS MiB | reference peak RSS MiB | β density | reference / tiled (wall, CPU) | rounds |")
print("|---|---|---|---|---|---|---|---|---|---|")
for n in sorted({k[1] for k in runs if k[0] == "infer"}):
    dense, tiled, ref = (med(("infer", n, f)) for f in ("dense", "tiled", "reference"))
    cd, ct, cr = (med(("infer", n, f), "cpu_ms") for f in ("dense", "tiled", "reference"))
    both = lambda w, c: "—" if w is None else f"{w:.0f} ({c:.0f})"
    dens = med(("infer", n, "tiled"), "beta_density") if runs.get(("infer", n, "tiled")) and "beta_density" in runs[("infer", n, "tiled")][0] else None
    ratio = f"{ref / tiled:.1f}×, {cr / ct:.1f}×" if ref and tiled else "—"
    count = max(len(runs.get(("infer", n, f), [])) for f in ("dense", "tiled", "reference"))
    print(f"| {n} | {both(dense, cd)} | {both(tiled, ct)} | {both(ref, cr)} | {fmt(med(('infer', n, 'tiled'), 'peak_rss_MiB'))} | "
          f"{fmt(med(('infer', n, 'dense'), 'peak_rss_MiB'))} | {fmt(med(('infer', n, 'reference'), 'peak_rss_MiB'))} | "
          f"{fmt(dens, 4) if dens is not None else '—'} | {ratio} | {count} |")
ours, ref = med(("train_step", 1000, "dense")), med(("train_step", 1000, "reference"))
print()
co, cr = med(("train_step", 1000, "dense"), "cpu_ms"), med(("train_step", 1000, "reference"), "cpu_ms")
print(f"train step (forward + BCE backward + Adam), batch 16 × N 1000: ours {fmt(ours)} ms (CPU {fmt(co)}) "
      f"(peak RSS {fmt(med(('train_step', 1000, 'dense'), 'peak_rss_MiB'))} MiB), reference {fmt(ref)} ms (CPU {fmt(cr)}) "
      f"(peak RSS {fmt(med(('train_step', 1000, 'reference'), 'peak_rss_MiB'))} MiB)")
PY

# The same output: both forms against the reference's outputs on the reference's own input.
for n in $compare_sizes; do
    /usr/bin/python3 "$root/scripts/pointdsc_reference_bench.py" --threads "$threads" --save "$out/case_$n.pt" --sizes "$n"
    "$bench" --threads="$threads" --compare="$out/case_$n.pt"
done
