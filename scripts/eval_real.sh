#!/usr/bin/env bash
# Every accuracy figure of the README, in one run, each backend side by side with SGBM, all with the
# command line's defaults (no flags: max disparity 256 input px, scale auto, 32 iterations):
#   - Middlebury 2001 (six scenes, ../shared/data/middlebury2001),
#   - the Middlebury 2006 Aloe pair from Debian's opencv-doc at full and at half size,
#   - generated wide-range scenes (disparities to 192 px) from a seed no training run uses,
#   - the ground-truth-free measure (photometric error, left-right consistency) on the unlabelled real pairs:
#     ETH3D two-view, MiddEval3 quarter size, Karlsruhe frames 30-39 (frames 0-29 may be trained on).
# Usage: bash scripts/eval_real.sh [OUT_DIR] [-- extra eval options, e.g. --model FILE]
# Needs a build (scripts/build.sh), python3-opencv and opencv-doc (scripts/install_deps.sh), ../shared/data.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-out/eval_real}"
shift || true
[ "${1:-}" = "--" ] && shift
EXTRA=("$@")
MLG=build/devel/lib/mlg_stereo/mlg_stereo
[ -x "$MLG" ] || MLG=build/bin/mlg_stereo
DATA=../shared/data
ALOE=/usr/share/doc/opencv-doc/examples/data
mkdir -p "$OUT/data"

# The Aloe pair in the MiddEval3 layout (im0.png, im1.png, disp0GT.pfm with inf = unknown), full and half size.
/usr/bin/python3 - "$ALOE" "$OUT/data" <<'PY'
import os, sys
import cv2, numpy as np
src, dst = sys.argv[1], sys.argv[2]
left, right = cv2.imread(src + '/aloeL.jpg'), cv2.imread(src + '/aloeR.jpg')
gt = cv2.imread(src + '/aloeGT.png', cv2.IMREAD_GRAYSCALE).astype(np.float32)  # disparity in px, 0 unknown
def write(folder, l, r, d):
    os.makedirs(folder, exist_ok=True)
    cv2.imwrite(folder + '/im0.png', l)
    cv2.imwrite(folder + '/im1.png', r)
    d = np.where(d > 0, d, np.inf).astype('<f4')
    with open(folder + '/disp0GT.pfm', 'wb') as f:
        f.write(b'Pf\n%d %d\n-1.0\n' % (d.shape[1], d.shape[0]))
        f.write(np.flipud(d).tobytes())
write(dst + '/aloe_full/aloe', left, right, gt)
half = lambda im: cv2.resize(im, (im.shape[1] // 2, im.shape[0] // 2), interpolation=cv2.INTER_AREA)
write(dst + '/aloe_half/aloe', half(left), half(right),
      cv2.resize(gt, (gt.shape[1] // 2, gt.shape[0] // 2), interpolation=cv2.INTER_NEAREST) / 2.0)
PY
TEXTURES=()
[ -d "${MLG_TEXTURES:-$HOME/.cache/mlg_stereo/textures}" ] && TEXTURES=(--textures "${MLG_TEXTURES:-$HOME/.cache/mlg_stereo/textures}")
"$MLG" scenes --out "$OUT/data/generated" --count 8 --size 640x320 --max-disp 192 --realistic "${TEXTURES[@]}" \
  --seed 900001 >/dev/null

run() {  # name dataset root [eval options]
  local name=$1 kind=$2 root=$3
  shift 3
  echo "== $name" >&2
  "$MLG" eval --dataset "$kind" --root "$root" --backend mlg,sgbm --out "$OUT/$name" "$@" "${EXTRA[@]}" \
    > "$OUT/$name.md" 2> "$OUT/$name.log"
}
run middlebury2001 middlebury2001 "$DATA/middlebury2001"
run aloe_full middeval3 "$OUT/data/aloe_full"
run aloe_half middeval3 "$OUT/data/aloe_half"
run generated middeval3 "$OUT/data/generated"
run eth3d eth3d "$DATA/eth3d_two_view_images"
run middeval3_q middeval3 "$DATA/middeval3_q_images"
run karlsruhe_30_39 sequence "$DATA/karlsruhe_0023" --pairs "$(seq -f %06g -s, 30 39)"

# One summary table: the mean rows of every run.
{
  echo "| set | backend | bad 2 % (holes as errors) | EPE px | photometric error | LR consistency % | density % |"
  echo "|---|---|---|---|---|---|---|"
  for name in middlebury2001 aloe_full aloe_half generated eth3d middeval3_q karlsruhe_30_39; do
    /usr/bin/python3 - "$OUT/$name/results.json" "$name" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
for backend, b in j['backends'].items():
    m = b['mean'] if b['mean'].get('evaluated_pixels') else None
    pairs = [p for p in b['pairs'] if 'photometric_error' in p]
    f = lambda v: '%.2f' % v if v is not None else ''
    if m:
        print('| %s | %s | %s | %s | | | %s |' % (sys.argv[2], backend, f(m['bad_2']), f(m['epe']), f(100 * m['density'])))
    if pairs:
        mean = lambda k: sum(p[k] for p in pairs) / len(pairs)
        print('| %s | %s | | | %s | %s | %s |' % (sys.argv[2], backend, f(mean('photometric_error')),
                                                f(mean('lr_consistency')), f(100 * mean('density'))))
PY
  done
} | tee "$OUT/summary.md"
