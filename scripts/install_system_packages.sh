#!/usr/bin/env bash
# Installs the Debian packages that the firmware build, the AVR simulator and the browser test need.
# As root it installs what is missing; otherwise it says what to install and the tests that need
# them are skipped with a reason.
set -euo pipefail
PACKAGES=(make gcc gcc-avr avr-libc arduino-core-avr arduino-builder simavr libsimavr-dev chromium)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "system packages: all present (${PACKAGES[*]})"
  exit 0
fi
if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null; then
  echo "system packages: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  echo "system packages: installed"
else
  echo "system packages: missing ${missing[*]} and not root, so not installing them."
  echo "  Install them with: sudo apt-get install --no-install-recommends ${missing[*]}"
  echo "  Until then the firmware and browser tests are skipped (pytest -ra shows why)."
fi
