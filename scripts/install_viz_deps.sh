#!/usr/bin/env bash
# Debian packages for `motionprior render` (offscreen OpenGL: EGL or OSMesa on Mesa's llvmpipe,
# no GPU needed) and for the browser-viewer tests (headless chromium). Idempotent: when every
# package is already installed it only runs dpkg-query and exits, with no apt-get update.
set -euo pipefail
PKGS=(
  libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri  # EGL + llvmpipe software rasteriser
  libosmesa6                                   # OSMesa fallback (MUJOCO_GL=osmesa)
  chromium                                     # headless browser for tests/test_serve.py
  fonts-dejavu-core                            # text in chromium screenshots
)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "viz deps: all installed"
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO=sudo
echo "viz deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
