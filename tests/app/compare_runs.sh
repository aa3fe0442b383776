#!/bin/sh
# Runs every shipped scenario with two builds of clearview and compares what they wrote: log.csv, every
# column but the timings (solve_us, build_us), and summary.json, every key but the times (wall_time_s,
# real_time_factor, solve_us, the tracker's and the renderer's ms). A change meant to change no result
# (issue 30's structural steps, a faster path) is checked with it against the build before; with one build
# given twice it checks that a run is reproduced exactly (the ctest app.runs_reproduce_exactly).
#
#   tests/app/compare_runs.sh OLD_CLEARVIEW NEW_CLEARVIEW OUT_DIR DATA_DIR [--set KEY=VALUE]...
#
# Exit 0: every scenario the same; 1: a scenario differs (named, with the first differing line); 2: usage.
# Needs only a POSIX shell, awk and cmp.
set -u
if [ $# -lt 4 ]; then
  echo "usage: $0 OLD_CLEARVIEW NEW_CLEARVIEW OUT_DIR DATA_DIR [--set KEY=VALUE]..." >&2
  exit 2
fi
old=$1 new=$2 out=$3 data=$4
shift 4
[ -x "$old" ] && [ -x "$new" ] || { echo "$0: $old or $new is not an executable" >&2; exit 2; }
[ -d "$data/scenarios" ] || { echo "$0: $data/scenarios: no such folder" >&2; exit 2; }
rm -rf "$out" && mkdir -p "$out" || exit 2

# log.csv without its timing columns (found by name in the header).
strip_log() {
  awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) if ($i == "solve_us" || $i == "build_us") skip[i] = 1 }
           { line = ""; for (i = 1; i <= NF; ++i) if (!(i in skip)) line = line $i ","; print line }' "$1"
}
# summary.json without its times (one key per line as clearview writes it; the timing objects skipped whole).
strip_summary() {
  awk '/"(solve_us|tracker_ms)": \{/ { inside = 1; next }
       inside && /^ *\},?$/ { inside = 0; next }
       inside { next }
       /"(wall_time_s|real_time_factor|render_ms_p50)":/ { next }
       { print }' "$1"
}

status=0
for scenario in "$data"/scenarios/*.ini; do
  name=$(basename "$scenario" .ini)
  same=1
  for build in old new; do
    eval bin=\$$build
    if ! CLEARVIEW_DATA="$data" "$bin" sim --scenario "$scenario" --out "$out/$build/$name" --headless \
         --no-plots --quiet "$@" > "$out/$build-$name.txt" 2>&1; then
      echo "$name: the $build build failed (exit code), see $out/$build-$name.txt" >&2
      status=1
      continue 2
    fi
    strip_log "$out/$build/$name/log.csv" > "$out/$build-$name.log"
    strip_summary "$out/$build/$name/summary.json" > "$out/$build-$name.summary"
  done
  for part in log summary; do
    if ! cmp -s "$out/old-$name.$part" "$out/new-$name.$part"; then
      first=$(cmp "$out/old-$name.$part" "$out/new-$name.$part" 2>&1 | head -1)
      echo "$name: $part differs ($first)" >&2
      status=1
      same=0
    fi
  done
  [ $same -eq 1 ] && echo "$name: the same"
done
exit $status
