#!/usr/bin/env bash
# ctest `check_debian_mirror`: scripts/check_debian.sh finds the Debian archive in made-up apt configurations
# (deb822 .sources, one-line sources.list and .list files), skipping security, updates, disabled and
# third-party sources, and fails, saying so, when there is none.
set -euo pipefail
# shellcheck source=../../scripts/check_debian.sh
source "$(dirname "$0")/../../scripts/check_debian.sh"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
expect() {  # expect NAME WANTED: host_debian_mirror on $tmp/NAME prints WANTED ("" : must fail)
  local got rc=0
  got=$(host_debian_mirror "$tmp/$1" 2>"$tmp/$1.err") || rc=$?
  if [ -z "$2" ]; then
    if [ "$rc" = 0 ] || ! grep -q -- "--mirror" "$tmp/$1.err"; then
      echo "FAIL $1: expected an error naming --mirror, got '$got' (rc $rc)"; failures=$((failures + 1))
    else echo "ok   $1: $(cat "$tmp/$1.err")"; fi
  elif [ "$rc" != 0 ] || [ "$got" != "$2" ]; then
    echo "FAIL $1: expected '$2', got '$got' (rc $rc: $(cat "$tmp/$1.err"))"; failures=$((failures + 1))
  else echo "ok   $1: $got"; fi
}

# deb822, as Debian 12 and 13 install it: a third-party file sorts first, security after the archive.
mkdir -p "$tmp/deb822/sources.list.d"
cat >"$tmp/deb822/sources.list.d/aaa-thirdparty.sources" <<'S'
Types: deb
URIs: https://repo-c.invalid/node_20.x
Suites: nodistro
Components: main
S
cat >"$tmp/deb822/sources.list.d/debian.sources" <<'S'
# a comment
Types: deb-src
URIs: http://mirror-src.invalid/debian
Suites: trixie
Components: main

Types: deb
URIs: http://mirror-off.invalid/debian
Suites: trixie
Components: main
Enabled: no

types: deb deb-src
uris: http://mirror-a.invalid/debian/ http://mirror-b.invalid/debian
suites: trixie trixie-updates
components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb
URIs: http://mirror-a.invalid/debian-security
Suites: trixie-security
Components: main
S
expect deb822 http://mirror-a.invalid/debian

# deb822 with the security stanza first and no blank line at the end of the file.
mkdir -p "$tmp/deb822b/sources.list.d"
printf 'Types: deb\nURIs: http://mirror-s.invalid/debian-security\nSuites: bookworm-security\n\nTypes: deb\nURIs: http://mirror-d.invalid/debian\nSuites: bookworm bookworm-updates' \
  >"$tmp/deb822b/sources.list.d/debian.sources"
expect deb822b http://mirror-d.invalid/debian

# One-line format: comments, options in brackets, security and third-party lines are passed over.
mkdir -p "$tmp/list"
cat >"$tmp/list/sources.list" <<'S'
# deb http://mirror-commented.invalid/debian bookworm main
deb https://repo-c.invalid/apt cloud-sdk-bookworm main
deb http://mirror-s.invalid/debian-security bookworm-security main
deb-src http://mirror-src.invalid/debian bookworm main
deb [arch=amd64 signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] http://mirror-e.invalid/debian bookworm main contrib
S
expect list http://mirror-e.invalid/debian

# A .list file in sources.list.d, no sources.list.
mkdir -p "$tmp/dotlist/sources.list.d"
echo "deb http://mirror-f.invalid/debian stable main" >"$tmp/dotlist/sources.list.d/debian.list"
expect dotlist http://mirror-f.invalid/debian

# Nothing usable: an error that says to pass --mirror.
mkdir -p "$tmp/none/sources.list.d"
echo "deb http://mirror-s.invalid/debian-security bookworm-security main" >"$tmp/none/sources.list"
expect none ""
expect missing ""

# The host's own configuration gives some archive URI (this machine is a Debian machine).
if [ -d /etc/apt ] && host=$(host_debian_mirror /etc/apt 2>/dev/null); then
  case "$host" in http://*|https://*|ftp://*|file:*) echo "ok   host: $host" ;;
    *) echo "FAIL host: '$host' is not a URI"; failures=$((failures + 1)) ;; esac
fi
[ "$failures" = 0 ] || { echo "$failures failure(s)"; exit 1; }
