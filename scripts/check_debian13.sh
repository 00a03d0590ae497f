#!/usr/bin/env bash
# Builds the whole package and runs every test on Debian 13 (trixie: libtorch 2.6, OpenCV 4.10, roscpp 1.17)
# in a cached debootstrap root; see scripts/check_debian.sh for the options (--libtorch-only, --fresh, ...).
exec bash "$(dirname "$0")/check_debian.sh" --release trixie "$@"
