#!/usr/bin/env bash
# Installs cdpm's build and test dependencies from Debian's packages. Idempotent: packages
# already present are not touched, and apt is not called at all when nothing is missing.
set -euo pipefail
packages=(build-essential cmake ninja-build pkg-config libeigen3-dev libsundials-dev libyaml-cpp-dev
          catch2 libbenchmark-dev python3 python3-matplotlib python3-numpy)
# Optional: Debian's OpenMPI for cdpm_workspace's multi-process runs (found by CMake when
# present). Opt-in, so a plain CI install stays small: CDPM_MPI=1 bash scripts/install_deps.sh
if [ "${CDPM_MPI:-0}" = 1 ]; then packages+=(libopenmpi-dev openmpi-bin); fi
# Optional: Debian's clang and its sanitizer/libFuzzer runtimes, for the sanitizer build of CI and
# scripts/fuzz.sh (which also installs them itself when missing): CDPM_CLANG=1
if [ "${CDPM_CLANG:-0}" = 1 ]; then packages+=(clang libclang-rt-14-dev); fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all dependencies present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
echo "install_deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
