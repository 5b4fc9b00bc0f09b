#!/usr/bin/env bash
# Set-up for a fresh machine: system packages, then the pinned Python environment.
# Safe to re-run; it installs only what is missing.
# ROVER_RUNTIME=1 (the docker image): only what serving needs, no dev tools, no browser.
set -euo pipefail
VENV=${VENV:-.venv}
RUNTIME=${ROVER_RUNTIME:-0}

need_apt=()
# open3d 0.20 fails to import without libusb; the browser test needs chromium.
dpkg -s libusb-1.0-0 >/dev/null 2>&1 || need_apt+=(libusb-1.0-0)
if [ "$RUNTIME" != 1 ]; then
    dpkg -s chromium >/dev/null 2>&1 || need_apt+=(chromium)
fi
if [ ${#need_apt[@]} -gt 0 ]; then
    if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
    echo "bootstrap: installing system packages: ${need_apt[*]}"
    $SUDO apt-get update -q
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${need_apt[@]}"
fi

if [ ! -x "$VENV/bin/python" ]; then
    python3.11 -m venv "$VENV" 2>/dev/null || python3 -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install -q --upgrade pip
if [ "$RUNTIME" = 1 ]; then
    "$VENV/bin/python" -m pip install -q --no-cache-dir .
else
    "$VENV/bin/python" -m pip install -q -e ".[dev]"
fi
echo "bootstrap: environment ready in $VENV"
