#!/usr/bin/env bash
# install-deps.sh: put every Debian package octrace needs on a Debian 12 machine.
#
# Idempotent and quiet: when every package is already installed it prints
# nothing and touches nothing (no apt-get update, no network). Run as root, or
# through sudo when not root. The list below is the single source of truth for
# the project's system dependencies; CI runs this script too.
set -eu

PKGS=(
  # toolchain
  build-essential cmake pkg-config git clang libclang-rt-14-dev
  # libraries the C code links against
  libzstd-dev libxxhash-dev libyaml-dev libpng-dev libgmp-dev libmpfr-dev
  # C++ adapters: OpenVDB, CGAL, and OpenEXR's C API, assimp's C API
  libopenvdb-dev libimath-dev libtbb-dev libboost-dev libblosc-dev libopenexr-dev libcgal-dev libassimp-dev
  # scene data packages
  libcgal-demo assimp-testmodels
  # reference renderer for the speed comparison, and the engines behind sweeps
  libopenvdb-tools parallel zstd hyperfine valgrind
  # statistics and plots (Debian's python3, /usr/bin/python3)
  python3 python3-numpy python3-scipy python3-pandas python3-statsmodels python3-matplotlib python3-yaml
)

missing=()
for p in "${PKGS[@]}"; do
  s=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [ "$s" = "install ok installed" ] || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0

SUDO=
[ "$(id -u)" -eq 0 ] || SUDO=sudo
echo "install-deps: installing ${#missing[@]} package(s): ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq >/dev/null
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done" >&2
