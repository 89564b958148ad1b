#!/usr/bin/env bash
# Scripted editor test: Neovim headless edits a copy of the shipped CALVIN
# domain through `bladec lsp` (see e2e.lua). Usage: e2e.sh PATH/TO/bladec
set -euo pipefail
bladec=$(realpath "${1:?usage: e2e.sh PATH/TO/bladec}")
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../../.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp -r "$repo/domains/calvin" "$work/calvin"
cd "$work/calvin"
E2E_DIR="$here" BLADEC="$bladec" timeout 180 nvim --headless --clean -u NONE -c "luafile $here/e2e.lua"
