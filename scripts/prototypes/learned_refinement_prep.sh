#!/bin/bash
# Research prototype (issue 20), not part of the build or the tests: the inputs of
# learned_refinement.py. Generates the training scenes (seeds 770001/770101, which no selection or test set
# uses) and the selection scenes (the seeds of scripts/eval_real.sh and of docs/training.md's full-size
# frames), then runs the shipped default (mlg) and SGBM over them and over the real selection pairs
# (Middlebury 2001 tsukuba and venus, the Scene Flow sample, Karlsruhe 30-39); no test pair is touched.
# Usage: [MLG_DIR=mlg_norefine] bash scripts/prototypes/learned_refinement_prep.sh [OUT (default /tmp/lr)]
#   (about 15 min on 2 cores; MLG_DIR=mlg_norefine: the default's outputs without the band refinement, --refine 0)
set -euo pipefail
cd "$(dirname "$0")/../.."
B=build/devel/lib/mlg_stereo/mlg_stereo
[ -x "$B" ] || { echo "build the package first: $B is missing" >&2; exit 1; }
R=${1:-/tmp/lr}
O=$R/out
D=../shared/data
[ -d "$D" ] || { echo "needs ../shared/data beside the checkout" >&2; exit 1; }
M=${MLG_DIR:-mlg}
EXTRA=(); [ "$M" = mlg ] || EXTRA=(--refine 0)
TEX=(--textures "${MLG_TEXTURES:-$HOME/.cache/mlg_stereo/textures}")
scenes() {  # dir count size range seed
  [ -d "$1" ] || nice "$B" scenes --out "$1" --count "$2" --size "$3" --max-disp "$4" --realistic "${TEX[@]}" --seed "$5" >/dev/null
}
run() {  # name "backends" infer's input options...: each backend's outputs in $O/name/{mlg dir,sgbm}
  local name=$1 backends=$2 be dir opts
  shift 2
  for be in $backends; do
    dir=sgbm opts=()
    [ "$be" = mlg ] && dir=$M opts=("${EXTRA[@]}")
    [ -d "$O/$name/$dir" ] || nice "$B" infer "$@" --backend "$be" "${opts[@]}" --out "$O/$name/$dir" \
      > "$O/$name.$dir.log" 2>&1
  done
}
mkdir -p "$O"
scenes "$R/train640" 40 640x320 192 770001
scenes "$R/train_full" 6 1280x1024 256 770101
scenes "$R/sel_generated" 8 640x320 192 900001
scenes "$R/sel_full" 4 1280x1024 256 900501
both="mlg sgbm"
run sel_gen "$both" --sequence "$R/sel_generated" --dataset middeval3 --max-disp 192
run sel_full "$both" --sequence "$R/sel_full" --dataset middeval3 --max-disp 256
for p in tsukuba venus; do
  run sel_$p "$both" --left $D/middlebury2001/$p/im2.png --right $D/middlebury2001/$p/im6.png --max-disp 32
done
run sel_sf "$both" --left $D/sceneflow_sample/RGB_cleanpass/left/A-0032-0006.png \
  --right $D/sceneflow_sample/RGB_cleanpass/right/A-0032-0006.png --max-disp 192
for i in $(seq -f %06g 30 39); do
  run sel_ka_$i "$both" --left $D/karlsruhe_0023/I1_$i.png --right $D/karlsruhe_0023/I2_$i.png --max-disp 176
done
for i in $(seq -f %06g 0 29); do  # the frames training may use (unlabelled; SELF > 0)
  run train_ka_$i mlg --left $D/karlsruhe_0023/I1_$i.png --right $D/karlsruhe_0023/I2_$i.png --max-disp 176
done
run train640 "$both" --sequence "$R/train640" --dataset middeval3 --max-disp 192
run train_full "$both" --sequence "$R/train_full" --dataset middeval3 --max-disp 256
echo "inputs in $R"
