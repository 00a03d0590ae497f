#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: installs everything, builds, then runs launch/demo.launch with
# its shipped default settings (the mlg backend and the shipped model) on a real pair, the Middlebury 2006
# Aloe pair from Debian's opencv-doc package. depth_snapshot stores the first frame's disparity, depth and
# coloured cloud in out/demo/ and ends the launch. The command line then writes the same pair's outputs
# with `mlg_stereo infer` into out/aloe_mlg/ (and SGBM's into out/aloe_sgbm/) for comparison.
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
mkdir -p out
rm -rf out/demo

# 1. The node: demo.launch publishes the pair with camera_info (f = 3740 px, B = 160 mm, cx_r - cx_l = 270 px)
#    and runs stereo_depth on it; roslaunch starts a ROS master if none runs.
export PATH=/usr/bin:$PATH  # ROS's python tools need Debian's python3
set +u
source build/devel/setup.bash
set -u
roslaunch mlg_stereo demo.launch left:="$data/aloeL.jpg" right:="$data/aloeR.jpg" snapshot:="$PWD/out/demo" \
  2>&1 | tee out/demo_launch.log | grep -E "ready:|depth_snapshot:|ERROR|FATAL" || true
if [ ! -f out/demo/cloud.ply ]; then
  echo "demo.launch stored no frame: see out/demo_launch.log" >&2
  exit 1
fi

# 2. The command line on the same pair, with its defaults: a range of 256 input pixels, matched at the scale
#    that fits the shipped model's trained range (outputs stay at full size); SGBM searches the same range.
bin=$(find build -type f -name mlg_stereo -perm -u+x | head -n 1)
calib=(--fx 3740 --baseline 0.16 --cx 641 --cx-right 911 --cy 555)  # as demo.launch
"$bin" infer --left "$data/aloeL.jpg" --right "$data/aloeR.jpg" "${calib[@]}" --out out/aloe_mlg
"$bin" infer --backend sgbm --left "$data/aloeL.jpg" --right "$data/aloeR.jpg" "${calib[@]}" --out out/aloe_sgbm
echo "Results: out/demo/ (the node: disparity.pfm, disparity_color.png, depth.pfm, cloud.ply), out/aloe_mlg/, out/aloe_sgbm/"
