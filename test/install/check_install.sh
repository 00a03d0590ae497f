#!/usr/bin/env bash
# The installed tree runs on its own. Installs the build into a temporary DESTDIR, moves it elsewhere (so no
# path can lead back to the staging folder, the build or the checkout), then:
#  - the installed command line finds its configurations and the shipped default model in the installed
#    share folder, and `infer` runs on a generated pair with them;
#  - training checkpoints are not installed;
#  - the installed stereo_depth_node starts against a roscore of its own, loads the shipped model from the
#    installed tree, and turns a pair sent by the installed stereo_pair_publisher into the depth and cloud
#    that the installed depth_snapshot stores.
# Usage: check_install.sh BUILD_DIR
set -euo pipefail
build=$(realpath "$1")
tmp=$(mktemp -d)
roscore_pid=""
cleanup() {
  [ -n "$roscore_pid" ] && kill "$roscore_pid" 2>/dev/null && wait "$roscore_pid" 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

DESTDIR="$tmp/stage" cmake --install "$build" >"$tmp/install.log" 2>&1 || { cat "$tmp/install.log"; fail "cmake --install"; }
mv "$tmp/stage" "$tmp/moved"
root="$tmp/moved"
cli=$(find "$root" -type f -name mlg_stereo -perm -u+x | head -1)
[ -n "$cli" ] || fail "no installed mlg_stereo command line"
model=$(find "$root" -name mlg_stereo_default.safetensors | head -1)
[ -n "$model" ] || fail "the shipped default model is not installed"
[ -n "$(find "$root" -name mlg_stereo_live.safetensors | head -1)" ] || fail "the live model (stereo_depth.launch's) is not installed"
[ -n "$(find "$root" -name tiny_live.json | head -1)" ] || fail "the live model's configuration is not installed"
[ -z "$(find "$root" -path '*checkpoint*' | head -1)" ] || fail "training checkpoints are installed"
[ -n "$(find "$root" -name stereo_depth.rviz | head -1)" ] || fail "the rviz configuration is not installed"
[ -n "$(find "$root" -name demo.launch | head -1)" ] || fail "the launch files are not installed"
unset MLG_STEREO_SHARE_DIR

"$cli" info --config tiny >"$tmp/info.log" 2>&1 || { cat "$tmp/info.log"; fail "installed info --config tiny"; }
"$cli" scenes --out "$tmp/pair" --count 1 --size 256x160 --max-disp 24 --seed 3 >/dev/null
"$cli" infer --left "$tmp/pair/scene_000/im0.png" --right "$tmp/pair/scene_000/im1.png" --iters 2 \
  --out "$tmp/out" >"$tmp/infer.log" 2>&1 || { cat "$tmp/infer.log"; fail "installed infer"; }
grep -q "loading model (mlg, $root" "$tmp/infer.log" || { cat "$tmp/infer.log"; fail "infer did not load the installed model"; }
[ -f "$tmp/out/disparity.pfm" ] || fail "infer wrote no disparity"
echo "installed command line: OK ($cli)"

node=$(find "$root" -type f -name stereo_depth_node -perm -u+x | head -1)
[ -n "$node" ] || fail "no installed stereo_depth_node"
export ROS_MASTER_URI="http://localhost:$((20000 + RANDOM % 20000))"
export ROSCONSOLE_STDOUT_LINE_BUFFERED=1
port=${ROS_MASTER_URI##*:}
roscore -p "$port" >"$tmp/roscore.log" 2>&1 &
roscore_pid=$!
for _ in $(seq 50); do rosnode list >/dev/null 2>&1 && break; sleep 0.2; done
# As the install space's setup.bash would: its own library folder first (not the devel space's).
nodelet_lib=$(find "$root" -name libmlg_stereo_nodelet.so | head -1)
[ -n "$nodelet_lib" ] || fail "the nodelet library is not installed"
export LD_LIBRARY_PATH="$(dirname "$nodelet_lib"):${LD_LIBRARY_PATH:-}"
timeout 90 "$node" __name:=installed_depth _warmup_width:=64 _warmup_height:=64 >"$tmp/node.log" 2>&1 &
node_pid=$!
for _ in $(seq 300); do grep -q "ready:" "$tmp/node.log" && break; kill -0 "$node_pid" 2>/dev/null || break; sleep 0.2; done
# The ready line names the matcher with its model file, which must be the installed one.
grep -q "ready:.*$root" "$tmp/node.log" || { cat "$tmp/node.log"; fail "the installed node did not start on the installed model"; }
# A pair through the installed node: the installed publisher sends the generated pair with its camera_info,
# the installed depth_snapshot stores the first frame's outputs and ends.
bin_dir=$(dirname "$node")
"$bin_dir/stereo_pair_publisher" _left:="$tmp/pair/scene_000/im0.png" _right:="$tmp/pair/scene_000/im1.png" \
  _fx:=200.0 _baseline:=0.1 _rate:=2.0 >"$tmp/publisher.log" 2>&1 &
publisher_pid=$!
timeout 60 "$bin_dir/depth_snapshot" _out_dir:="$tmp/snapshot" >"$tmp/snapshot.log" 2>&1 || true
kill "$publisher_pid" "$node_pid" 2>/dev/null || true
wait "$publisher_pid" "$node_pid" 2>/dev/null || true
[ -f "$tmp/snapshot/depth.pfm" ] && [ -f "$tmp/snapshot/cloud.ply" ] ||
  { cat "$tmp/node.log" "$tmp/snapshot.log"; fail "the installed node gave no depth for a pair"; }
echo "installed stereo_depth_node on a pair: OK"
echo "1 passed, 0 failed"
