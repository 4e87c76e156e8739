#!/usr/bin/env bash
# Creates .venv in the repository (first use only) and installs sbmb with the given extras.
# Usage: tools/setup.sh [EXTRAS]   e.g. tools/setup.sh test,bench
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
extras=${1:-}
venv="$repo/.venv"
stamp="$venv/.installed-${extras:-base}"
if [[ ! -x "$venv/bin/python" ]]; then
    python3 -m venv "$venv"
fi
if [[ ! -f "$stamp" || "$repo/pyproject.toml" -nt "$stamp" ]]; then
    "$venv/bin/python" -m pip install -q --upgrade pip >/dev/null
    spec="$repo"
    [[ -n "$extras" ]] && spec="$repo[$extras]"
    "$venv/bin/python" -m pip install -q -e "$spec"
    touch "$stamp"
fi
