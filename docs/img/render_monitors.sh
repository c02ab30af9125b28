#!/bin/sh
# Draws the shipped spec's monitors for docs/monitors.md: docs/img/driving_monitor.*.svg.
# Needs Graphviz's `dot` (e.g. `apt-get install graphviz`) and the venv (`make .venv/.installed`).
set -eu
cd "$(dirname "$0")/../.."
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
.venv/bin/hprl-ltl compile specs/driving.ltl --svg -o "$out" > /dev/null
cp "$out"/driving_monitor.*.svg docs/img/
