#!/bin/sh
# Regenerates data/example/readme_figure.png, the README's report figure, from the bundled
# example: the shear-reversal read-off of silica_reversal_2per_s.csv, then `shearrev report`,
# whose eta_rev(gamma) figure (PNG, with its SVG and CSV beside it) is copied here.
#
#   data/example/make-readme-figure.sh            # uses build/dev/apps/shearrev/shearrev
#   SHEARREV=path/to/shearrev data/example/make-readme-figure.sh
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
shearrev=${SHEARREV:-$root/build/dev/apps/shearrev/shearrev}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT INT TERM
cd "$root"
"$shearrev" reversal data/example/silica_reversal_2per_s.csv \
  --profile calibration/ares_g2_cone25mm_0.1rad.toml --eta0 0.98 --out "$tmp/rev" >/dev/null
"$shearrev" report "$tmp/rev/silica_reversal_2per_s" --out "$tmp/report.html" \
  --title "shearrev example" >/dev/null
cp "$tmp"/report_files/*-eta-rev.png "$here/readme_figure.png"
echo "wrote $here/readme_figure.png"
