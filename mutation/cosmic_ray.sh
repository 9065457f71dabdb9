#!/usr/bin/env bash
# Run one cosmic-ray session (docs/mutation.md) in a throw-away copy of HEAD, since cosmic-ray edits files in place.
# usage: mutation/cosmic_ray.sh mutation/cr_superposition.toml WORKDIR   (from the repository root, venv in .venv)
set -euo pipefail
config=$(realpath "$1")
work=$2
venv=$(realpath .venv)
mkdir -p "$work"
git archive HEAD | tar -x -C "$work"
cd "$work"  # the copy's fluidbench is first on sys.path (python -m pytest puts the cwd first)
export PATH="$venv/bin:$PATH"
session=session.sqlite
[ -f "$session" ] || { cosmic-ray init "$config" "$session"; cr-filter-operators "$session" "$config";
                       if grep -q line-filter "$config"; then cr-filter-lines --config "$config" "$session"; fi; }
cosmic-ray exec "$config" "$session"
cr-report --show-pending "$session" | tail -n 3
