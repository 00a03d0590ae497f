#!/usr/bin/env bash
# The GPU check in one command, for a machine with a CUDA GPU and PyTorch but no ROS or OpenCV:
#  1. builds the libtorch-only configuration against that PyTorch's libtorch (build_gpu/),
#  2. runs its tests (the fp32-vs-bf16 comparison, which skips on a CPU, runs here),
#  3. benchmarks the paper's S and L sizes at 640x480 with 8 and 32 iterations in fp32 and bf16, and G at
#     2880x1984 with 32 iterations (bf16), with peak memory,
#  4. writes OUT/gpu_check.json (every case) and OUT/gpu_check.md (one table).
# About 10 minutes on one H100. Usage:
#   bash scripts/gpu_check.sh [--out DIR] [--device cuda|cuda:N|cpu] [--build DIR] [--skip-build] [--quick]
# --quick runs the tiny configuration at small sizes instead (the CPU self-test of this script, run by the
# test command with --device cpu on an existing build).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=out/gpu_check DEVICE=cuda BUILD=build_gpu SKIP_BUILD=0 QUICK=0
while [ $# -gt 0 ]; do
  case "$1" in
    --out) OUT=$2; shift 2 ;;
    --device) DEVICE=$2; shift 2 ;;
    --build) BUILD=$2; shift 2 ;;
    --skip-build) SKIP_BUILD=1; shift ;;
    --quick) QUICK=1; shift ;;
    *) echo "gpu_check.sh: unknown option '$1' (see the comment at the top of the script)" >&2; exit 2 ;;
  esac
done
PY=$(command -v python3 || true)
[ -n "$PY" ] || { echo "gpu_check.sh: python3 is needed (PyTorch's libtorch, and the report)" >&2; exit 1; }
mkdir -p "$OUT"

if [ "$SKIP_BUILD" = 0 ]; then
  prefix=$("$PY" -c 'import torch; print(torch.utils.cmake_prefix_path)')
  cmake -S . -B "$BUILD" -DMLG_STEREO_WITH_ROS=OFF -DCMAKE_DISABLE_FIND_PACKAGE_OpenCV=TRUE \
    -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release >"$OUT/configure.log"
  cmake --build "$BUILD" -j"$(nproc)" >"$OUT/build.log"
  (cd "$BUILD" && ctest --output-on-failure) | tee "$OUT/ctest.log" | tail -3
fi
MLG="$BUILD/bin/mlg_stereo"
[ -x "$MLG" ] || MLG="$BUILD/devel/lib/mlg_stereo/mlg_stereo"
[ -x "$MLG" ] || { echo "gpu_check.sh: no mlg_stereo in $BUILD" >&2; exit 1; }
"$MLG" info --config tiny >"$OUT/info.txt"

precisions=(--precision fp32 --precision bf16)
[ "$DEVICE" = cpu ] && precisions=(--precision fp32)  # reduced precision is CUDA-only
bench() {  # name, then bench options
  local name=$1
  shift
  echo "== $name" >&2
  "$MLG" bench --device "$DEVICE" --no-sgbm --json "$OUT/$name.json" "$@" >"$OUT/$name.log" 2>&1 ||
    { tail -5 "$OUT/$name.log" >&2; return 1; }
}
if [ "$QUICK" = 1 ]; then
  bench tiny --config tiny --size 128x96 --iters 1 --iters 2 --runs 1 "${precisions[@]}"
  bench tiny_large --config tiny --size 192x128 --iters 2 --runs 1 "${precisions[@]}"
else
  bench vits --config vits --size 640x480 --iters 8 --iters 32 --runs 5 "${precisions[@]}"
  bench vitl --config vitl --size 640x480 --iters 8 --iters 32 --runs 5 "${precisions[@]}"
  g_precision=(--precision bf16)
  [ "$DEVICE" = cpu ] && g_precision=(--precision fp32)
  bench vitg --config vitg --size 2880x1984 --iters 32 --runs 2 --max-disp 768 "${g_precision[@]}"
fi

"$PY" - "$OUT" <<'PY'
import glob, json, os, sys
out = sys.argv[1]
cases = []
for f in sorted(glob.glob(os.path.join(out, '*.json'))):
    if os.path.basename(f) == 'gpu_check.json':
        continue
    cases += json.load(open(f))['cases']
json.dump({'cases': cases}, open(os.path.join(out, 'gpu_check.json'), 'w'), indent=2)
rows = ['| configuration | size | iterations | precision | device | total ms | per iteration ms | peak MB |',
        '|---|---|---|---|---|---|---|---|']
for c in cases:
    rows.append('| %s | %dx%d | %d | %s | %s | %.1f | %.2f | %.0f |' % (
        c['config'], c['width'], c['height'], c['iterations'], c['precision'], c['device'], c['total_ms'],
        c['stages_ms'].get('lgru_per_iteration', float('nan')), c['peak_memory_mb']))
open(os.path.join(out, 'gpu_check.md'), 'w').write('\n'.join(rows) + '\n')
print('\n'.join(rows))
PY
echo "wrote $OUT/gpu_check.json and $OUT/gpu_check.md"
