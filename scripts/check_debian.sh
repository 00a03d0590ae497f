#!/usr/bin/env bash
# Builds and tests the whole package on a fresh Debian release inside a root made with debootstrap from the
# Debian archive: trixie (Debian 13: libtorch 2.6, OpenCV 4.10, roscpp 1.17) from a Debian 12 machine, or a
# bare bookworm (Debian 12) to check that the README's commands work on a machine that has nothing yet.
# The root is cached between runs; the checkout (tracked and untracked files, no build folders) is copied in
# and ../shared, when present, is mounted read-only beside it so the data tests run too. Inside, it runs
# exactly the README's test command (scripts/run_tests.sh: install, build, every test).
#
# usage: bash scripts/check_debian.sh [--release trixie|bookworm] [--root DIR] [--mirror URL] [--libtorch-only] [--cuda] [--fresh]
#   --release NAME   Debian release (default trixie)
#   --root DIR       where the root lives (default ~/.cache/mlg_stereo/<release>[-cuda]-root)
#   --cuda           Debian 13's CUDA libtorch (libtorch-cuda-dev, nvidia-cuda-toolkit; contrib, non-free)
#                    instead of the CPU one; every test runs on the CPU, the CUDA ones skip. Where NVIDIA's
#                    cuDNN download is out of reach, a stand-in inside the root (scripts/cudnn_stand_in.sh)
#   --mirror URL     Debian archive to bootstrap from (default: the host's, from its apt sources)
#   --show-mirror    print the mirror that would be used and exit
#   --libtorch-only  build and test only the libtorch-only configuration (network, trainer, bench)
#   --fresh          remove the cached root first
# Needs root or sudo (debootstrap, chroot, mounts). Prints the run time of each phase.
set -euo pipefail

# The Debian archive the host's apt uses: the first enabled `deb` source whose suites include a release name
# itself (bookworm, trixie, stable, ...; not -security, -updates or a third-party suite), from deb822 files
# (ETC/sources.list.d/*.sources: Types, URIs, Suites, Enabled) or one-line ones (ETC/sources.list,
# ETC/sources.list.d/*.list). ETC defaults to /etc/apt. Prints the URI (without a trailing /); fails, saying
# so, when there is none.
host_debian_mirror() {
  local etc=${1:-/etc/apt}
  local releases=" buster bullseye bookworm trixie forky duke sid oldoldstable oldstable stable testing unstable "
  local files=() f
  [ -f "$etc/sources.list" ] && files+=("$etc/sources.list")
  for f in "$etc"/sources.list.d/*.list "$etc"/sources.list.d/*.sources; do [ -f "$f" ] && files+=("$f"); done
  local uri
  uri=$(awk -v releases="$releases" '
    function is_release(suites,   n, i, s) {
      n = split(suites, s, /[ \t]+/)
      for (i = 1; i <= n; i++) if (s[i] != "" && index(releases, " " s[i] " ")) return 1
      return 0
    }
    function archive(u) { return u ~ /^(https?|ftp|file):/ }
    function stanza_end() {
      if (types ~ /(^|[ \t])deb([ \t]|$)/ && enabled !~ /^(no|false|0)$/ && is_release(suites)) {
        n = split(uris, u, /[ \t]+/)
        for (i = 1; i <= n; i++) if (archive(u[i])) { print u[i]; found = 1; exit }
      }
      types = uris = suites = enabled = ""
    }
    FNR == 1 { if (deb822) stanza_end(); deb822 = (FILENAME ~ /\.sources$/) }
    deb822 {
      if ($0 ~ /^[ \t]*$/) { stanza_end(); next }
      if ($0 ~ /^#/) next
      key = tolower($0); sub(/:.*/, "", key)
      value = $0; sub(/^[^:]*:[ \t]*/, "", value); sub(/[ \t]+$/, "", value)
      if (key == "types") types = value
      else if (key == "uris") uris = value
      else if (key == "suites") suites = value
      else if (key == "enabled") enabled = tolower(value)
      next
    }
    $1 == "deb" {
      line = $0; sub(/#.*/, "", line); gsub(/\[[^]]*\]/, "", line)   # comments and [option=value ...]
      n = split(line, w, /[ \t]+/)
      j = 0; for (i = 1; i <= n; i++) if (w[i] != "") a[++j] = w[i]
      if (j >= 3 && archive(a[2]) && is_release(a[3])) { print a[2]; found = 1; exit }
    }
    END { if (deb822 && !found) stanza_end() }   # exit runs END too
  ' "${files[@]}" /dev/null)
  if [ -z "$uri" ]; then
    echo "check_debian.sh: no Debian archive among the apt sources in $etc; pass --mirror URL" >&2
    return 1
  fi
  echo "${uri%/}"
}

# Sourced (for its functions, e.g. by the tests): stop here.
if [ "${BASH_SOURCE[0]}" != "$0" ]; then return 0; fi

cd "$(dirname "$0")/.."
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
RELEASE=trixie
ROOT=""
MIRROR=""
MODE=full
CUDA=0
FRESH=0
SHOW_MIRROR=0
while [ $# -gt 0 ]; do
  case "$1" in
    --release) RELEASE="$2"; shift 2 ;;
    --root) ROOT="$2"; shift 2 ;;
    --mirror) MIRROR="$2"; shift 2 ;;
    --show-mirror) SHOW_MIRROR=1; shift ;;
    --libtorch-only) MODE=libtorch; shift ;;
    --fresh) FRESH=1; shift ;;
    --cuda) CUDA=1; shift ;;
    -h|--help) sed -n '2,19p' "$0"; exit 0 ;;
    *) echo "check_debian.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[ -n "$MIRROR" ] || MIRROR=$(host_debian_mirror /etc/apt)
if [ "$SHOW_MIRROR" = 1 ]; then echo "$MIRROR"; exit 0; fi
case "$RELEASE" in
  trixie|bookworm) ;;
  *) echo "check_debian.sh: --release '$RELEASE': expected trixie or bookworm" >&2; exit 2 ;;
esac
if [ "$CUDA" = 1 ] && [ "$RELEASE" != trixie ]; then
  echo "check_debian.sh: --cuda needs --release trixie (Debian 13 has the CUDA libtorch)" >&2; exit 2
fi
COMPONENTS=main
FLAVOUR=""
if [ "$CUDA" = 1 ]; then COMPONENTS="main contrib non-free non-free-firmware"; FLAVOUR=-cuda; fi
[ -n "$ROOT" ] || ROOT="${HOME}/.cache/mlg_stereo/${RELEASE}${FLAVOUR}-root"

phase_start=$(date +%s)
run_start=$phase_start
phase() {
  local now; now=$(date +%s)
  echo "== $1 (previous phase $((now - phase_start)) s)"
  phase_start=$now
}

if [ "$FRESH" = 1 ]; then $SUDO rm -rf "$ROOT"; fi
if [ ! -f "$ROOT/.mlg_root_ready" ]; then
  phase "debootstrap $RELEASE into $ROOT from $MIRROR"
  command -v debootstrap >/dev/null || { $SUDO apt-get update -qq && $SUDO apt-get install -y -qq debootstrap >/dev/null; }
  $SUDO mkdir -p "$ROOT"
  $SUDO debootstrap --variant=minbase --components="${COMPONENTS// /,}" "$RELEASE" "$ROOT" "$MIRROR" >/dev/null
  echo "deb $MIRROR $RELEASE $COMPONENTS" | $SUDO tee "$ROOT/etc/apt/sources.list" >/dev/null
  $SUDO touch "$ROOT/.mlg_root_ready"
fi

mounts=()
cleanup() {
  for ((i = ${#mounts[@]} - 1; i >= 0; i--)); do $SUDO umount -l "${mounts[$i]}" 2>/dev/null || true; done
}
trap cleanup EXIT
bind() {  # bind SOURCE TARGET [ro]
  $SUDO mkdir -p "$2"
  $SUDO mount --bind "$1" "$2"
  mounts+=("$2")
  if [ "${3:-}" = ro ]; then $SUDO mount -o remount,bind,ro "$2"; fi
}
bind /proc "$ROOT/proc"
bind /sys "$ROOT/sys"
bind /dev "$ROOT/dev"
bind /dev/pts "$ROOT/dev/pts"
$SUDO cp /etc/resolv.conf "$ROOT/etc/resolv.conf"
# roslaunch contacts its own server by this machine's host name: the root must resolve it as the host does.
$SUDO cp /etc/hosts "$ROOT/etc/hosts"

phase "copy the checkout"
SRC="$ROOT/work/mlg_stereo"
$SUDO rm -rf "$SRC"
$SUDO mkdir -p "$SRC"
git ls-files -z --cached --others --exclude-standard | $SUDO tar -c --null -T - -f - | $SUDO tar -x -C "$SRC" -f -
if [ -d ../shared ]; then bind "$(cd ../shared && pwd)" "$ROOT/work/shared" ro; fi

in_root() { $SUDO chroot "$ROOT" /usr/bin/env -i HOME=/root PATH=/usr/sbin:/usr/bin:/sbin:/bin LANG=C.UTF-8 \
  bash -c "$1"; }

in_root 'cat /etc/debian_version'
TORCH_PACKAGES=libtorch-dev
if [ "$CUDA" = 1 ]; then
  TORCH_PACKAGES="libtorch-cuda-dev nvidia-cuda-toolkit"
  phase "cuDNN for the CUDA libtorch"
  in_root 'cd /work/mlg_stereo && bash scripts/cudnn_stand_in.sh package'
fi
if [ "$MODE" = libtorch ]; then
  phase "install libtorch-only dependencies"
  in_root "export DEBIAN_FRONTEND=noninteractive; apt-get update -qq && apt-get install -y -qq --no-install-recommends \
    build-essential cmake $TORCH_PACKAGES libopenblas0-pthread libgtest-dev libgmock-dev >/dev/null"
  [ "$CUDA" = 0 ] || in_root 'cd /work/mlg_stereo && bash scripts/cudnn_stand_in.sh library'
  phase "build and test the libtorch-only configuration"
  in_root 'cd /work/mlg_stereo && cmake -S . -B build_libtorch_only -DMLG_STEREO_WITH_ROS=OFF \
    -DCMAKE_DISABLE_FIND_PACKAGE_OpenCV=TRUE >/dev/null && cmake --build build_libtorch_only -j"$(nproc)" && \
    cd build_libtorch_only && ctest --output-on-failure'
else
  phase "install, build and run every test (scripts/run_tests.sh)"
  if [ "$CUDA" = 1 ]; then
    # The toolkit's glx-alternative-nvidia points libGL.so.1 at a driver this root does not have (cv2 then
    # fails to import): back to Mesa's.
    in_root 'cd /work/mlg_stereo && MLG_STEREO_TORCH=cuda bash scripts/install_deps.sh && bash scripts/cudnn_stand_in.sh library \
      && update-alternatives --set glx /usr/lib/mesa-diverted >/dev/null'
  fi
  TORCH=cpu
  [ "$CUDA" = 0 ] || TORCH=cuda
  in_root "cd /work/mlg_stereo && MLG_STEREO_TORCH=$TORCH bash scripts/run_tests.sh"
fi
in_root 'dpkg-query -W -f="\${Package} \${Version}\n" libtorch-dev libtorch-cuda-dev nvidia-cuda-toolkit nvidia-cudnn \
  libopencv-dev libroscpp-dev catkin 2>/dev/null || true'
phase "done: $RELEASE build and tests passed in $(( $(date +%s) - run_start )) s"
