#!/usr/bin/env bash
# End-to-end speed of `shearrev reversal` (issue 16): the command on a generated 10^7-sample raw
# file as CSV (two columns, `# sample_rate_hz`, no time column: what a DAQ writes), TDMS and our
# HDF5, beside one mawk pass summing a column of the same CSV, in the same run. Prints wall,
# user, sys and peak memory (GNU time), the ratio to mawk, and the size of the outputs.
#
# Usage: bash bench/command_benchmark.sh [SHEARREV] [WORKDIR] [-- extra reversal options]
#   SHEARREV  the binary (default build/release/apps/shearrev/shearrev)
#   WORKDIR   where the ~0.6 GB of inputs are generated once and kept (default $TMPDIR or /tmp)
# The file: 5 1/s, 500 reversals of 10 strain, 10 kHz (1.003e7 samples), noise and 16-bit ADC,
# the bundled ARES-G2 profile; each command runs twice and the second (page cache warm) counts.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-build/release/apps/shearrev/shearrev}
work=${2:-${TMPDIR:-/tmp}/shearrev_command_bench}
shift $(( $# > 2 ? 2 : $# ))
[ "${1:-}" = "--" ] && shift
extra=("$@")
profile=calibration/ares_g2_cone25mm_0.1rad.toml
mkdir -p "$work"
[ -x "$bin" ] || { echo "command_benchmark: no binary at $bin (build it first)" >&2; exit 2; }
gtime=/usr/bin/time
[ -x "$gtime" ] || { echo "command_benchmark: GNU time (/usr/bin/time, Debian package time) is needed" >&2; exit 2; }

csv=$work/raw_1e7.csv
if [ ! -f "$csv" ]; then
  echo "generating $csv ..."
  "$bin" synth reversal --profile "$profile" --rate 5 --legs 501 --sample-rate 10000 \
    --noise-V 0.002 --strain-noise-V 0.0002 --seed 16 --out "$work/with_time.csv" \
    --truth "$work/truth.json" > /dev/null
  # Drop the time column (keep the metadata lines, whose `sample_rate_hz` gives the time base).
  mawk -F, 'BEGIN { OFS = "," } /^#/ { print; next } { print $2, $3 }' "$work/with_time.csv" > "$csv.tmp"
  mv "$csv.tmp" "$csv"
  rm -f "$work/with_time.csv"
fi
for ext in tdms h5; do
  [ -f "$work/raw_1e7.$ext" ] || "$bin" convert "$csv" "$work/raw_1e7.$ext" > /dev/null
done

# run LABEL CMD...: the second of two runs, "wall user sys maxrss_kB"
run() {
  local label=$1
  shift
  "$@" > /dev/null 2>&1 || { echo "command_benchmark: '$label' failed" >&2; "$@" >&2; exit 1; }
  "$gtime" -f "%e %U %S %M" -o "$work/time.txt" "$@" > /dev/null 2>&1
  read -r wall user sys rss < "$work/time.txt"
  printf '%s %s %s %s %s\n' "$label" "$wall" "$user" "$sys" "$rss"
}

results=$work/results.txt
: > "$results"
run mawk mawk -F, '{ s += $2 } END { print s }' "$csv" >> "$results"
run "info_csv" "$bin" info "$csv" >> "$results"
for ext in csv tdms h5; do
  rm -rf "$work/out_$ext"
  run "reversal_$ext" "$bin" reversal "$work/raw_1e7.$ext" --profile "$profile" --eta0 0.98 \
    --out "$work/out_$ext" "${extra[@]}" >> "$results"
done
mawk_wall=$(awk '$1 == "mawk" { print $2 }' "$results")
echo
echo "input: $(du -m "$csv" | cut -f1) MB CSV, $(du -m "$work/raw_1e7.tdms" | cut -f1) MB TDMS, $(du -m "$work/raw_1e7.h5" | cut -f1) MB HDF5; $(nproc) cores"
printf '%-14s %8s %8s %8s %10s %10s\n' command wall_s user_s sys_s peak_MB x_mawk
while read -r label wall user sys rss; do
  printf '%-14s %8.2f %8.2f %8.2f %10.0f %10.2f\n' "$label" "$wall" "$user" "$sys" "$((rss / 1024))" \
    "$(awk -v a="$wall" -v b="$mawk_wall" 'BEGIN { print a / b }')"
done < "$results"
for ext in csv tdms h5; do
  echo "outputs of reversal_$ext: $(du -sm "$work/out_$ext" | cut -f1) MB ($(cd "$work/out_$ext" && find . -type f -printf '%P %s\n' | awk '{ printf "%s %.1f MB; ", $1, $2 / 1e6 }'))"
done
