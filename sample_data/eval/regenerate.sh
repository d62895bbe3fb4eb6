#!/bin/sh
# Regenerates the fixed evaluation set (objects/, images/, gt/) from scene.json with
# synth-scene. BIN: the build's bin folder (default: build/bin of the repository).
set -e
here=$(cd "$(dirname "$0")" && pwd)
BIN=${BIN:-$here/../../build/bin}
BIN=$(cd "$BIN" && pwd)
cd "$here"
"$BIN/synth-scene" scene.json --objects objects --images images --gt gt "$@"
