#!/usr/bin/env bash
# Idempotent setup for a fresh Debian 12/13 machine (root, no GPU):
# Vulkan CPU driver (Mesa lavapipe >= 24.3), a virtual environment in .venv, pinned Python deps.
set -euo pipefail
cd "$(dirname "$0")/.."

SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
need_apt=0
for pkg in mesa-vulkan-drivers libvulkan1 libgl1 libegl1; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need_apt=1
done
lvp_version() { dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null | sed 's/^[0-9]*://' | cut -d. -f1,2; }
if [ -f /etc/debian_version ] && grep -q '^12' /etc/debian_version; then
  # Debian 12's Mesa 22.3 lavapipe cannot render for SAPIEN; the backports build (25.x) can.
  if ! python3 -c "import sys; v='$(lvp_version)'; sys.exit(0 if v and tuple(map(int, v.split('.'))) >= (24, 3) else 1)"; then
    need_apt=1
    if ! grep -rqs bookworm-backports /etc/apt/sources.list /etc/apt/sources.list.d/; then
      echo "deb http://deb.debian.org/debian bookworm-backports main" | $SUDO tee /etc/apt/sources.list.d/bookworm-backports.list >/dev/null
    fi
    BACKPORTS="-t bookworm-backports"
  fi
fi
if [ "$need_apt" -eq 1 ]; then
  $SUDO apt-get update -qq
  # shellcheck disable=SC2086
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq ${BACKPORTS:-} mesa-vulkan-drivers libvulkan1
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq libgl1 libegl1
fi

[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
# The CPU build of torch first: a bare `torch` requirement would pull a multi-GB CUDA build.
.venv/bin/python -m pip install -q torch==2.13.0
.venv/bin/python -m pip install -q -r requirements.lock
# The `ray` extra (clsdp benchmark --executor ray, docs/cluster.md), which its tests need; CLSDP_NO_RAY=1 leaves it out.
[ "${CLSDP_NO_RAY:-0}" = 1 ] || .venv/bin/python -m pip install -q -r requirements-ray.lock
.venv/bin/python -m pip install -q --no-deps -e .
echo "setup done: $(.venv/bin/python -c 'import clsdp, torch, mani_skill; print("clsdp", clsdp.__version__, "torch", torch.__version__, "mani_skill", mani_skill.__version__)')"
