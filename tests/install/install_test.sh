#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The library as a user meets it (issue 18 item 1): `cmake --install` into a temporary prefix,
# examples/ configured and built against that prefix alone with find_package(gmf), then run on
# a pair, and their transforms compared with the installed `gmf register` on the same inputs.
# The pair is the real redkitchen 0-6 pair when ../shared is beside the clone (its ground truth
# checked), and always a synthetic RGB-D pair made by the installed `gmf synth` (with images,
# for the GMF example).
#   tests/install/install_test.sh BUILD_DIR SOURCE_DIR SHARED_DIR
set -euo pipefail
build=$1 source=$2 shared=$3
tmp=$(mktemp -d "${TMPDIR:-/tmp}/gmf-install-test.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
prefix=$tmp/prefix
fail() { echo "install_test: $*" >&2; exit 1; }
run_logged() {  # NAME COMMAND...: runs it, and shows its log only when it fails
  local name=$1; shift
  "$@" >"$tmp/$name.log" 2>&1 || { tail -n 40 "$tmp/$name.log" >&2; fail "$name failed"; }
}

run_logged install cmake --install "$build" --prefix "$prefix"
for f in lib/cmake/gmf/gmfConfig.cmake lib/cmake/gmf/gmfConfigVersion.cmake \
         include/gmf/version.hpp include/gmf/pipeline/register_pair.hpp bin/gmf; do
  [ -e "$prefix/$f" ] || fail "cmake --install did not install $f"
done
with_torch=$(sed -n 's/^#define GMF_WITH_TORCH \([01]\)$/\1/p' "$prefix/include/gmf/version.hpp")

# Nothing from the build tree: only the prefix (and the system's packages) may be found.
run_logged configure cmake -S "$source/examples" -B "$tmp/examples" \
  -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF
grep -q "gmf_DIR:PATH=$prefix/lib/cmake/gmf" "$tmp/examples/CMakeCache.txt" ||
  fail "find_package(gmf) did not take the installed package"
run_logged build cmake --build "$tmp/examples" -j "${GMF_JOBS:-2}"
[ "$with_torch" = 0 ] || [ -x "$tmp/examples/register_with_images" ] ||
  fail "a gmf with LibTorch installed no gmf::torch (register_with_images was not built)"

# The example's "T a b c d" rows against `gmf register --json`'s transform, to 1e-6.
same_transform() {  # EXAMPLE_OUTPUT CLI_JSON
  python3 - "$1" "$2" <<'PY'
import json, sys
rows = [list(map(float, l.split()[1:])) for l in open(sys.argv[1]) if l.startswith("T ")]
cli = json.load(open(sys.argv[2]))["transform"]
diff = max(abs(a - b) for r, c in zip(rows, cli) for a, b in zip(r, c))
if len(rows) != 4 or diff > 1e-6:
    sys.exit(f"install_test: the example's transform differs from gmf register's by {diff}")
PY
}

real=$shared/data/real/3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6
if [ -d "$real" ]; then
  "$tmp/examples/register_pair" "$real/cloud_bin_6.ply" "$real/cloud_bin_0.ply" \
    "$real/gt_T_0_6.txt" >"$tmp/real.txt"
  "$prefix/bin/gmf" register "$real/cloud_bin_6.ply" "$real/cloud_bin_0.ply" --method ransac \
    --json "$tmp/real.json" >/dev/null
  same_transform "$tmp/real.txt" "$tmp/real.json"
  # The ground truth: 3DMatch's success thresholds (15 degrees, 30 cm).
  awk '/^RE_deg/ { if (!($2 < 15 && $4 < 30)) { print "install_test: real pair " $0; exit 1 } }
       END { if (NR == 0) exit 1 }' "$tmp/real.txt" || fail "the real pair was not registered"
  echo "install_test: real 0-6 pair: $(grep RE_deg "$tmp/real.txt")"
else
  echo "install_test: no $real: the real pair is skipped"
fi

# A synthetic pair: the first 3DMatch-like pair of one scene (gt.log: p_i = T p_j, source j).
run_logged synth "$prefix/bin/gmf" synth --out "$tmp/synth" --scenes 1 --fragments 4 --seed 7 \
  --train-fraction 1 --val-fraction 0 --quiet
log=$(find "$tmp/synth" -path '*benchmarks/3DMatch/*' -name gt.log | head -n 1)
[ -n "$log" ] || fail "gmf synth made no 3DMatch-like pair"
read -r i j _ < "$log"
frag=$(dirname "$log" | sed 's|benchmarks/3DMatch|fragments|')
src=$frag/cloud_bin_$j tgt=$frag/cloud_bin_$i
sed -n 2,5p "$log" >"$tmp/synth_gt.txt"
"$tmp/examples/register_pair" "$src.ply" "$tgt.ply" "$tmp/synth_gt.txt" >"$tmp/synth.txt"
"$prefix/bin/gmf" register "$src.ply" "$tgt.ply" --method ransac --json "$tmp/synth.json" >/dev/null
same_transform "$tmp/synth.txt" "$tmp/synth.json"
awk '/^RE_deg/ { if (!($2 < 15 && $4 < 30)) { print "install_test: synthetic pair " $0; exit 1 } }
     END { if (NR == 0) exit 1 }' "$tmp/synth.txt" || fail "the synthetic pair was not registered"
echo "install_test: synthetic pair $j -> $i: $(grep RE_deg "$tmp/synth.txt")"

if [ "$with_torch" = 1 ]; then
  weights=$prefix/share/gmf/models/pointdsc+gmf.pt
  [ -f "$weights" ] || fail "cmake --install did not install the shipped $weights"
  "$tmp/examples/register_with_images" "$src.ply" "$tgt.ply" "$src.color.png" "$tgt.color.png" \
    "$weights" >"$tmp/gmf.txt"
  "$prefix/bin/gmf" register "$src.ply" "$tgt.ply" --method pointdsc --weights "$weights" \
    --src-image "$src.color.png" --tgt-image "$tgt.color.png" --json "$tmp/gmf.json" >/dev/null
  same_transform "$tmp/gmf.txt" "$tmp/gmf.json"
  echo "install_test: GMF-PointDSC on the synthetic pair: $(head -n 1 "$tmp/gmf.txt")"
fi
# The installed Python package, when the build made one: it imports from the prefix alone and
# finds the shipped models installed beside it.
module=$(find "$prefix" -name '_gmf*.so' | head -n 1)
if [ -n "$module" ]; then
  python=$(sed -n 's/^Python3_EXECUTABLE:[A-Z]*=//p' "$build/CMakeCache.txt")
  PYTHONPATH=$(dirname "$(dirname "$module")") GMF_MODELS_DIR= "${python:-python3}" - \
    "$prefix" "$src.ply" "$tgt.ply" "$tmp/synth.json" <<'PY' || fail "the installed Python package"
import json, os, sys
import numpy as np
import gmf
prefix, src, tgt, cli = sys.argv[1:]
assert gmf.__file__.startswith(prefix), gmf.__file__
assert os.path.samefile(gmf.models_dir(), os.path.join(prefix, "share/gmf/models")), gmf.models_dir()
r = gmf.register(gmf.read_point_cloud(src), gmf.read_point_cloud(tgt), method="ransac")
diff = np.abs(r.transform - np.array(json.load(open(cli))["transform"])).max()
assert diff < 1e-9, diff
print(f"install_test: the installed Python package: {gmf.__file__}, same transform ({diff:.1e})")
PY
fi
echo "install_test: ok"
