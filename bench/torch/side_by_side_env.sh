# SPDX-License-Identifier: MIT
# Sourced by bench/torch/run_pointdsc{,_train}_side_by_side.sh with the build folder as its
# argument: sets `bench` (that build's gmf_torch_bench), `repeat` (REPEAT, default 3) and
# `threads` (THREADS, default 2), checks that both sides can run, gives both the same allocator
# and OpenMP settings, and makes the scratch folder `out` (removed on exit).
#
# glibc is told to keep freed memory (the setting of the reference numbers in issue 3; gmf links
# tcmalloc, which ignores it). OMP_WAIT_POLICY defaults to passive: on a shared machine libgomp's
# spinning threads get preempted and both sides' times would measure the scheduler.
caller="$(basename "$0")"
bench="$1/gmf_torch_bench"
repeat="${REPEAT:-3}"
threads="${THREADS:-2}"
[[ -x "$bench" ]] || { echo "$caller: $bench not found (build target gmf_torch_bench)" >&2; exit 1; }
/usr/bin/python3 -c "import torch" 2>/dev/null ||
    { echo "$caller: /usr/bin/python3 cannot import torch (apt-get install python3-torch)" >&2; exit 1; }
export MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=68719476736 OMP_NUM_THREADS="$threads"
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-passive}"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
