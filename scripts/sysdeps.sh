#!/usr/bin/env bash
# Install the Debian packages pycddlib's exact (GMP) build and scikit-sparse (CHOLMOD) need, when missing.
set -euo pipefail
need=()
for pkg in libcdd-dev libgmp-dev libsuitesparse-dev; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
done
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" -ne 0 ]; then
    echo "mascert needs the Debian packages: ${need[*]} (run as root, or install them with sudo apt-get install ${need[*]})" >&2
    exit 1
  fi
  echo "installing ${need[*]}"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
fi
