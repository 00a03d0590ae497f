#!/usr/bin/env bash
# cuDNN for Debian 13's CUDA libtorch in a build root without a GPU (scripts/check_debian.sh --cuda), where
# the nvidia-cudnn installer package, which downloads cuDNN from NVIDIA when it is installed, cannot reach
# NVIDIA. Nothing runs cuDNN code without a GPU, so a stand-in is enough to build and test on the CPU:
#   package   if NVIDIA's download site answers, the real installer; else an empty nvidia-cudnn package
#             (equivs) that provides libcudnn.so.9, so that libtorch-cuda-dev installs
#   library   after libtorch-cuda is installed: where no libcudnn.so.9 exists, a stub with that soname that
#             defines every cuDNN function the libtorch libraries import (each returns an error status), so
#             that programs linked with libtorch, and python3-torch-cuda, load
# For build roots only: on a machine with a GPU install the real nvidia-cudnn. Runs as root.
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
LIBDIR=/usr/lib/x86_64-linux-gnu
STUB_DIR=/usr/local/lib/mlg-cudnn-stand-in

case "${1:-}" in
  package)
    if dpkg-query -W -f='${Status}' nvidia-cudnn 2>/dev/null | grep -q "install ok installed"; then exit 0; fi
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends ca-certificates curl equivs >/dev/null
    if curl -sfI --max-time 20 https://developer.download.nvidia.com/compute/cudnn/ >/dev/null; then
      echo "cudnn_stand_in.sh: NVIDIA's download answers: the real nvidia-cudnn installer"
      apt-get install -y -qq --no-install-recommends nvidia-cudnn >/dev/null
      exit 0
    fi
    echo "cudnn_stand_in.sh: NVIDIA's download is out of reach: an empty nvidia-cudnn stand-in (this root only)"
    version=$(apt-cache show nvidia-cudnn | sed -n 's/^Version: //p' | head -1)
    work=$(mktemp -d)
    cat >"$work/nvidia-cudnn.ctl" <<EOF
Section: contrib/libs
Priority: optional
Standards-Version: 3.9.2
Package: nvidia-cudnn
Version: ${version}+mlgstandin
Provides: libcudnn-dev, libcudnn.so, libcudnn.so.9
Description: stand-in for NVIDIA's cuDNN installer (mlg_stereo build roots only)
 Lets libtorch-cuda-dev install without the vendor download; scripts/cudnn_stand_in.sh adds a stub
 libcudnn.so.9. Never for a machine that runs CUDA code.
EOF
    (cd "$work" && equivs-build nvidia-cudnn.ctl >/dev/null && dpkg -i ./nvidia-cudnn_*.deb >/dev/null)
    rm -rf "$work"
    ;;
  library)
    if ldconfig -p | grep -v "$STUB_DIR" | grep -q 'libcudnn\.so\.9 '; then exit 0; fi
    [ -f "$LIBDIR/libtorch_cuda.so" ] || { echo "cudnn_stand_in.sh: $LIBDIR/libtorch_cuda.so is not installed" >&2; exit 1; }
    mkdir -p "$STUB_DIR"
    # Every cuDNN function any libtorch library imports (libtorch_cuda, and libtorch_python for python3-torch-cuda).
    libraries=$(find "$LIBDIR" -maxdepth 1 -type f -name 'libtorch*.so*')
    # shellcheck disable=SC2086
    symbols=$(nm -D --undefined-only $libraries 2>/dev/null | awk '$2 ~ /^cudnn/ {sub(/@.*/, "", $2); print $2}' | sort -u)
    {
      echo "/* Stub cuDNN for a build root without a GPU (scripts/cudnn_stand_in.sh): never called there. */"
      for s in $symbols; do echo "int $s(void) { return 1001; /* CUDNN_STATUS_NOT_INITIALIZED */ }"; done
    } >"$STUB_DIR/cudnn_stub.c"
    echo 'libcudnn.so.9 { global: *; };' >"$STUB_DIR/cudnn_stub.map"  # the symbol version libtorch asks for
    gcc -shared -fPIC -O1 -Wl,-soname,libcudnn.so.9 -Wl,--version-script="$STUB_DIR/cudnn_stub.map" \
      -o "$STUB_DIR/libcudnn.so.9" "$STUB_DIR/cudnn_stub.c"
    ln -sf libcudnn.so.9 "$STUB_DIR/libcudnn.so"
    echo "$STUB_DIR" >/etc/ld.so.conf.d/mlg-cudnn-stand-in.conf
    ldconfig
    echo "cudnn_stand_in.sh: stub $STUB_DIR/libcudnn.so.9 with $(echo "$symbols" | wc -w) functions"
    ;;
  *) echo "usage: bash scripts/cudnn_stand_in.sh package|library" >&2; exit 2 ;;
esac
