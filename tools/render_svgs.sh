#!/usr/bin/env bash
# Renders every SVG under DIR to a PNG beside it, to look at the plots
# (rsvg-convert, Debian package librsvg2-bin).
#
#   bash tools/render_svgs.sh out/replay/motor
set -euo pipefail
dir="${1:?usage: render_svgs.sh DIR}"
command -v rsvg-convert >/dev/null || { echo "rsvg-convert not found: apt-get install librsvg2-bin" >&2; exit 1; }
find "$dir" -name '*.svg' | while read -r svg; do
    rsvg-convert "$svg" -o "${svg%.svg}.png"
    echo "${svg%.svg}.png"
done
