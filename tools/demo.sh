#!/usr/bin/env bash
# The README's first command: set up a fresh machine, then the main job: draw a bundled world
# with its sensors, and run a real server plus a controller over Zenoh (picture: demo-trail.png).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
.venv/bin/zenstage render worlds/s1.world --sensors -o s1.png
.venv/bin/zenstage sim worlds/s1.world --steps 50 --speed 0.4 0.2
.venv/bin/zenstage demo -o demo-trail.png
