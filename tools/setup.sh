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
    spec="$repo"
    [[ -n "$extras" ]] && spec="$repo[$extras]"
    echo "setting up $venv (pip install -e '$spec'; log in $venv/setup.log)" >&2
    if ! { "$venv/bin/python" -m pip install -q --upgrade pip &&
           "$venv/bin/python" -m pip install -q -e "$spec"; } >"$venv/setup.log" 2>&1; then
        tail -n 30 "$venv/setup.log" >&2
        echo "setup failed: see $venv/setup.log" >&2
        exit 1
    fi
    touch "$stamp"
fi
