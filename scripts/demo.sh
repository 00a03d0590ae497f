#!/usr/bin/env bash
# Installs everything, builds, and runs the main job on a real pair: the Middlebury 2006 Aloe pair that
# Debian's opencv-doc package ships. Results go to out/aloe_<backend>/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
bash scripts/build.sh
data=/usr/share/doc/opencv-doc/examples/data
if [ ! -f "$data/aloeL.jpg" ]; then
  # opencv-doc is large; take only the three Aloe files out of the package.
  tmp=$(mktemp -d)
  (cd "$tmp" && apt-get download opencv-doc >/dev/null && dpkg-deb --fsys-tarfile opencv-doc_*.deb |
     tar -x ./usr/share/doc/opencv-doc/examples/data/aloeL.jpg ./usr/share/doc/opencv-doc/examples/data/aloeR.jpg \
       ./usr/share/doc/opencv-doc/examples/data/aloeGT.png)
  data="$tmp/usr/share/doc/opencv-doc/examples/data"
fi
bin=$(find build -type f -name mlg_stereo -perm -u+x | head -n 1)
# Middlebury 2006 full size: f = 3740 px, B = 160 mm. The per-scene disparity offset is not in the package,
# so depth here is approximate (doffs taken as 0); disparity is exact to the pair.
calib=(--fx 3740 --baseline 0.16 --cx 641 --cy 555)
if [ -f models/mlg_stereo_default.safetensors ]; then
  # The shipped model (tiny) was trained on disparities up to 48 px; Aloe at full size reaches 270 px, so it
  # is matched at half size (outputs stay at full size). About 10 s on 2 CPU cores.
  "$bin" infer --left "$data/aloeL.jpg" --right "$data/aloeR.jpg" "${calib[@]}" --scale 0.5 --out out/aloe_mlg
  "$bin" infer --backend sgbm --left "$data/aloeL.jpg" --right "$data/aloeR.jpg" "${calib[@]}" --max-disp 256 --out out/aloe_sgbm
else
  echo "No default model found (models/mlg_stereo_default.safetensors): running SGBM."
  "$bin" infer --backend sgbm --left "$data/aloeL.jpg" --right "$data/aloeR.jpg" "${calib[@]}" --max-disp 256 --out out/aloe_sgbm
fi
echo "Results in out/"
