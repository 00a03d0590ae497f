#!/usr/bin/env bash
# The accuracy figures of the README in one run: every backend side by side with SGBM and the two dense
# baselines made from it (SGBM filled from the background as the KITTI devkit does, SGBM filled by the
# network), each set at its own disparity range (`eval` without --max-disp: the scene's calib.txt ndisp, else
# the dataset kind's default), scale auto, 32 iterations, holes counted as errors.
#
# Two groups of sets, kept apart:
#   selection  model choice, tuning, thresholds:
#              - generated wide-range scenes (disparities to 192 px, 640x320) from a seed no training run uses,
#              - Middlebury 2001 tsukuba and venus, the Scene Flow sample,
#              - without ground truth: Karlsruhe frames 30-39 (the same drive as training frames 0-29, seconds later).
#   test       used for no decision:
#              - Middlebury 2001 sawtooth, bull, poster, barn2 (quarter size),
#              - the Middlebury 2006 Aloe pair from Debian's opencv-doc at full and at half size,
#              - without ground truth: ETH3D two-view (27), MiddEval3 quarter size (12).
#              None of them comes from a camera, place or sequence that training saw.
# Usage: bash scripts/eval_real.sh [OUT_DIR] [selection|test|all|summary] [-- extra eval options, e.g. --model FILE]
# (summary: only rebuild OUT_DIR/summary.md from the runs already there)
# Needs a build (scripts/build.sh), python3-opencv and opencv-doc (scripts/install_deps.sh), ../shared/data.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-out/eval_real}"
shift || true
GROUP=all
case "${1:-}" in selection|test|all|summary) GROUP=$1; shift ;; esac
[ "${1:-}" = "--" ] && shift
EXTRA=("$@")
MLG=build/devel/lib/mlg_stereo/mlg_stereo
[ -x "$MLG" ] || MLG=build/bin/mlg_stereo
DATA=../shared/data
ALOE=/usr/share/doc/opencv-doc/examples/data
[ -d "$DATA" ] || { echo "eval_real.sh: $DATA is absent: the real pairs live there" >&2; exit 1; }
mkdir -p "$OUT/data"

# The Aloe pair in the MiddEval3 layout (im0.png, im1.png, disp0GT.pfm with inf = unknown, calib.txt with
# the range: ground truth up to 211 px at full size), full and half size.
/usr/bin/python3 - "$ALOE" "$OUT/data" <<'PY'
import os, sys
import cv2, numpy as np
src, dst = sys.argv[1], sys.argv[2]
left, right = cv2.imread(src + '/aloeL.jpg'), cv2.imread(src + '/aloeR.jpg')
gt = cv2.imread(src + '/aloeGT.png', cv2.IMREAD_GRAYSCALE).astype(np.float32)  # disparity in px, 0 unknown
def write(folder, l, r, d, ndisp):
    os.makedirs(folder, exist_ok=True)
    cv2.imwrite(folder + '/im0.png', l)
    cv2.imwrite(folder + '/im1.png', r)
    d = np.where(d > 0, d, np.inf).astype('<f4')
    with open(folder + '/disp0GT.pfm', 'wb') as f:
        f.write(b'Pf\n%d %d\n-1.0\n' % (d.shape[1], d.shape[0]))
        f.write(np.flipud(d).tobytes())
    with open(folder + '/calib.txt', 'w') as f:
        f.write('width=%d\nheight=%d\nndisp=%d\n' % (l.shape[1], l.shape[0], ndisp))
write(dst + '/aloe_full/aloe', left, right, gt, 256)
half = lambda im: cv2.resize(im, (im.shape[1] // 2, im.shape[0] // 2), interpolation=cv2.INTER_AREA)
write(dst + '/aloe_half/aloe', half(left), half(right),
      cv2.resize(gt, (gt.shape[1] // 2, gt.shape[0] // 2), interpolation=cv2.INTER_NEAREST) / 2.0, 128)
PY
TEXTURES=()
[ -d "${MLG_TEXTURES:-$HOME/.cache/mlg_stereo/textures}" ] && TEXTURES=(--textures "${MLG_TEXTURES:-$HOME/.cache/mlg_stereo/textures}")
[ "$GROUP" = test ] || [ "$GROUP" = summary ] || "$MLG" scenes --out "$OUT/data/generated" --count 8 --size 640x320 --max-disp 192 --realistic \
  "${TEXTURES[@]}" --seed 900001 >/dev/null

run() {  # group name dataset root [eval options]
  local group=$1 name=$2 kind=$3 root=$4
  shift 4
  [ "$GROUP" = all ] || [ "$GROUP" = "$group" ] || return 0
  echo "== $group/$name" >&2
  mkdir -p "$OUT/$group"
  "$MLG" eval --dataset "$kind" --root "$root" --backend mlg,sgbm --out "$OUT/$group/$name" "$@" "${EXTRA[@]}" \
    > "$OUT/$group/$name.md" 2> "$OUT/$group/$name.log"
}
run selection generated middeval3 "$OUT/data/generated"
run selection middlebury2001 middlebury2001 "$DATA/middlebury2001" --pairs tsukuba,venus
run selection sceneflow sceneflow "$DATA/sceneflow_sample"
run selection karlsruhe_30_39 sequence "$DATA/karlsruhe_0023" --pairs "$(seq -f %06g -s, 30 39)"
run test middlebury2001 middlebury2001 "$DATA/middlebury2001" --pairs sawtooth,bull,poster,barn2
run test aloe_full middeval3 "$OUT/data/aloe_full"
run test aloe_half middeval3 "$OUT/data/aloe_half"
run test eth3d eth3d "$DATA/eth3d_two_view_images"
run test middeval3_q middeval3 "$DATA/middeval3_q_images"

# One summary table: the mean rows of every run, per pixel set.
/usr/bin/python3 - "$OUT" <<'PY' | tee "$OUT/summary.md"
import glob, json, os, sys
out = sys.argv[1]
f = lambda v: '%.2f' % v if v is not None else ''
print('| group | set | range px | column | bad 1 % | bad 2 % | EPE px | bad 1 % where SGBM answers | bad 2 % there | '
      'EPE there | bad 2 % non-occluded | density % | photometric error | LR consistency % |')
print('|---|---|---|---|---|---|---|---|---|---|---|---|---|---|')
for group in ('selection', 'test'):
    for path in sorted(glob.glob(os.path.join(out, group, '*', 'results.json'))):
        j = json.load(open(path))
        name = os.path.basename(os.path.dirname(path))
        for column, b in j['backends'].items():
            ranges = sorted({p['range'] for p in b['pairs']})
            rng = str(ranges[0]) if len(ranges) == 1 else '%d-%d' % (ranges[0], ranges[-1])
            m, a, n = b.get('mean'), b.get('mean_sgbm_answers'), b.get('mean_nonocc')
            photo = [p for p in b['pairs'] if 'photometric_error' in p]
            if m and m.get('evaluated_pixels'):
                print('| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | | |' % (
                    group, name, rng, column, f(m['bad_1']), f(m['bad_2']), f(m['epe']), f(a['bad_1']), f(a['bad_2']),
                    f(a['epe']),
                    f(n['bad_2']) if n else '', f(100 * m['density'])))
            elif photo and not column.startswith('sgbm '):
                mean = lambda k: sum(p[k] for p in photo) / len(photo)
                print('| %s | %s | %s | %s | | | | | | | | %s | %s | %s |' % (
                    group, name, rng, column, f(100 * mean('density')), f(mean('photometric_error')),
                    f(mean('lr_consistency'))))
PY
