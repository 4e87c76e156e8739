#!/usr/bin/env bash
# Runs every test. Sets up .venv (with the test, bench and docs extras), the emulated Pico's rp2040js (npm ci
# in firmware/pico, pinned by its package-lock.json) and, when run as root, the Debian packages the firmware
# tests (AVR toolchain, simavr), the emulated Pico (node, npm), the live view's browser tests (chromium,
# chromium-driver) and tests/test_compiled.py (gcc, g++, Python's headers: it compiles the typed modules;
# the rest of the suite runs as Python, the compiled build is not made) need. Arguments go to pytest.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
debs=(gcc-avr avr-libc arduino-core-avr simavr libsimavr-dev make gcc g++ python3-dev chromium
      chromium-driver)
if [[ $(id -u) == 0 ]]; then
    missing=()
    for p in "${debs[@]}"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
    done
    command -v npm >/dev/null || missing+=(nodejs npm)  # the emulated Pico
    if ((${#missing[@]})); then
        echo "installing Debian packages: ${missing[*]}" >&2
        apt-get update -qq >&2
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
    fi
fi
"$repo/tools/setup.sh" test,bench,docs >&2
pico="$repo/firmware/pico"
if [[ ! -d "$pico/node_modules/rp2040js" || "$pico/package-lock.json" -nt "$pico/node_modules" ]]; then
    echo "installing rp2040js (npm ci in $pico)" >&2
    npm ci --prefix "$pico" --no-audit --no-fund --silent >&2
fi
cd "$repo"
exec "$repo/.venv/bin/python" -m pytest "$@"
