#!/usr/bin/env bash
# Set up a fresh machine for glshade: Mesa's EGL/OSMesa (Debian packages) and a virtual
# environment .venv with glshade installed editable. Plain: what `glshade demo` needs
# (no extras). --tests: what the test command and CI need, the extra glshade[dev] (the
# tests with glshade[bench] and glshade[ray], ruff, mypy, build, and glshade[docs], the
# documentation site's MkDocs), and Chromium for the
# playground test. Safe to run again: it installs only what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libgles2 libosmesa6)
if [ "${1:-}" = "--tests" ]; then
  PACKAGES+=(chromium)  # the playground test runs docs/playground.html in headless WebGL2
  PACKAGES+=(libusb-1.0-0)  # open3d (the open3d adapter's test) links it
fi
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  echo "setup: installing ${missing[*]}"
  # wait up to 5 minutes for another apt or dpkg (unattended upgrades, a second set-up)
  # to let go of its lock, rather than fail at once
  APT=(apt-get -o DPkg::Lock::Timeout=300)
  $SUDO "${APT[@]}" update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO "${APT[@]}" install -y -qq --no-install-recommends \
    "${missing[@]}" >/dev/null
fi

PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
if [ "${1:-}" = "--tests" ]; then
  .venv/bin/python -m pip install -q -e ".[dev]"
else
  .venv/bin/python -m pip install -q -e .
fi
echo "setup: ready ($(.venv/bin/python -c 'import glshade, moderngl; print("glshade", glshade.__version__, "moderngl", moderngl.__version__)'))"
