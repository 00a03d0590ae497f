#!/usr/bin/env bash
# Labels for the unlabelled real pairs that training may use (Karlsruhe 0023 frames 0-29, the two rtabmap
# pairs) from the whole precise pipeline as teacher: `mlg_stereo infer` with the command line's defaults (the
# default model at full scale, 32 iterations, band refinement, SGBM fusion, learned refinement), kept where
# it is confident: left-right consistent within 1 px (the mirrored pair matched the same way) and textured
# (mean gradient over a 5x5 window of at least 4 grey levels a pixel). Written in the MiddEval3 layout
# (im0.png, im1.png, disp0GT.pfm with inf = unknown, calib.txt), for `mlg_stereo train --dataset
# middeval3:DIR`. Never written into the repository: the default folder is a cache.
# Usage: bash scripts/make_teacher_labels.sh [OUT_DIR] [-- extra infer options]
# Needs a build (scripts/build.sh, or MLG_STEREO=path), python3-opencv, ../shared/data.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-$HOME/.cache/mlg_stereo/teacher_labels}"
shift || true
[ "${1:-}" = "--" ] && shift
EXTRA=("$@")
# MLG_STEREO names another binary (a copy, so that a rebuild during a long run leaves the teacher as it was).
MLG=${MLG_STEREO:-build/devel/lib/mlg_stereo/mlg_stereo}
[ -x "$MLG" ] || MLG=build/bin/mlg_stereo
DATA=../shared/data
[ -d "$DATA" ] || { echo "make_teacher_labels.sh: $DATA is absent: the unlabelled pairs live there" >&2; exit 1; }
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
mkdir -p "$OUT"

label() {  # name left right range
  local name=$1 left=$2 right=$3 range=$4 dir="$OUT/$1"
  [ -f "$dir/disp0GT.pfm" ] && return 0
  mkdir -p "$dir" "$WORK/$name"
  /usr/bin/python3 -c "import cv2,sys; [cv2.imwrite(o, cv2.flip(cv2.imread(i, cv2.IMREAD_UNCHANGED), 1)) for i, o in ((sys.argv[2], sys.argv[3]), (sys.argv[1], sys.argv[4]))]" \
    "$left" "$right" "$WORK/$name/mirror_left.png" "$WORK/$name/mirror_right.png"
  "$MLG" infer --left "$left" --right "$right" --max-disp "$range" --out "$WORK/$name/left" "${EXTRA[@]}" >/dev/null
  "$MLG" infer --left "$WORK/$name/mirror_left.png" --right "$WORK/$name/mirror_right.png" --max-disp "$range" \
    --out "$WORK/$name/right" "${EXTRA[@]}" >/dev/null
  /usr/bin/python3 - "$left" "$right" "$WORK/$name" "$dir" "$range" <<'PY'
import sys
import cv2, numpy as np
sys.path.insert(0, 'scripts')  # run from the repository root
from pfm import read_pfm, write_pfm
left_path, right_path, work, out, ndisp = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], int(sys.argv[5])
dl = read_pfm(work + '/left/disparity.pfm')
dr = np.fliplr(read_pfm(work + '/right/disparity.pfm'))  # the right view's disparity, x_r = x_l - d
h, w = dl.shape
xs = np.arange(w)[None, :].repeat(h, 0)
xr = np.round(xs - dl).astype(np.int64)
inside = np.isfinite(dl) & (xr >= 0) & (xr < w)
back = np.full_like(dl, np.nan)
rows = np.arange(h)[:, None].repeat(w, 1)
back[inside] = dr[rows[inside], xr[inside]]
consistent = inside & np.isfinite(back) & (np.abs(dl - back) <= 1.0)
grey = cv2.imread(left_path, cv2.IMREAD_GRAYSCALE).astype(np.float32)
gradient = np.abs(cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)) / 4 + np.abs(cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)) / 4
textured = cv2.blur(gradient, (5, 5)) >= 4.0
keep = consistent & textured
label = np.where(keep, dl, np.inf).astype('<f4')
cv2.imwrite(out + '/im0.png', cv2.imread(left_path, cv2.IMREAD_UNCHANGED))
cv2.imwrite(out + '/im1.png', cv2.imread(right_path, cv2.IMREAD_UNCHANGED))
write_pfm(out + '/disp0GT.pfm', label)
with open(out + '/calib.txt', 'w') as f:
    f.write('width=%d\nheight=%d\nndisp=%d\n' % (w, h, ndisp))
print('%s: %.1f %% of pixels labelled (consistent %.1f %%, textured %.1f %%)' % (
    out, 100 * keep.mean(), 100 * consistent.mean(), 100 * textured.mean()))
PY
}

for i in $(seq -f %06g 0 29); do
  label "karlsruhe_$i" "$DATA/karlsruhe_0023/I1_$i.png" "$DATA/karlsruhe_0023/I2_$i.png" 256
done
for left in "$DATA"/rtabmap_stereo_20hz/left/*.jpg; do
  label "rtabmap_$(basename "${left%.*}")" "$left" "$DATA/rtabmap_stereo_20hz/right/$(basename "$left")" 128
done
echo "labels in $OUT"
