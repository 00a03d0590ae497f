#!/usr/bin/env bash
# Installs the Debian packages whose images serve as photo textures for training scenes and unpacks them
# into a cache folder (default ~/.cache/mlg_stereo/textures; never committed). Usage:
#   bash scripts/prepare_textures.sh [DIR]      then   mlg_stereo train --realistic-scenes --textures DIR ...
# Sources: ufoai-textures and nexuiz-textures (game textures photographed from real surfaces: concrete,
# metal, wood, brick, ground, foliage), gnome-backgrounds (photographs), opencv-doc's sample photos.
# Evaluation scenes are never used as textures: opencv-doc's Aloe pair and every other stereo or flow pair
# in its data folder are left out.
set -euo pipefail
DIR="${1:-${HOME}/.cache/mlg_stereo/textures}"
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
PKGS="ufoai-textures nexuiz-textures gnome-backgrounds opencv-doc unzip"
if ! dpkg -s $PKGS >/dev/null 2>&1; then
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends $PKGS >/dev/null
fi
mkdir -p "$DIR"
if [ ! -f "$DIR/.complete" ]; then
  rm -rf "${DIR:?}"/*
  unzip -q -o /usr/share/games/ufoai/base/0textures.pk3 'textures/*.jpg' 'textures/*.png' -d "$DIR/ufoai"
  unzip -q -o /usr/share/games/nexuiz/data/textures.pk3 'textures/*.jpg' -d "$DIR/nexuiz"
  mkdir -p "$DIR/gnome" "$DIR/opencv"
  cp /usr/share/backgrounds/gnome/*.webp "$DIR/gnome/" 2>/dev/null || true
  DATA=/usr/share/doc/opencv-doc/examples/data
  for f in "$DATA"/*.jpg "$DATA"/*.png; do
    case "$(basename "$f")" in
      # stereo, flow and calibration pairs, and every picture of an evaluation scene
      aloe*|left*|right*|basketball*|rubberwhale*|graf*|leuven*|Blender_Suzanne*|box*|pic*|*tsukuba*) ;;
      *) cp "$f" "$DIR/opencv/" ;;
    esac
  done
  touch "$DIR/.complete"
fi
echo "textures in $DIR: $(find "$DIR" -type f \( -name '*.jpg' -o -name '*.png' -o -name '*.webp' \) | wc -l) files"
