#!/usr/bin/env bash
# install-deps.sh: install simfilter's build and test dependencies from Debian (idempotent).
set -euo pipefail
pkgs=(build-essential cmake pkg-config
      ocl-icd-opencl-dev opencl-headers pocl-opencl-icd clinfo
      libeigen3-dev libcli11-dev googletest libgtest-dev libbenchmark-dev
      python3-numpy python3-scipy)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
echo "install-deps: all ${#pkgs[@]} packages present"
