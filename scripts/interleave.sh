#!/usr/bin/env bash
# interleave.sh OLD NEW REPEAT OUTDIR TASK...
#
# Old-versus-new timing on one machine: `solve` every task REPEAT times with
# each binary, interleaved (run r: old then new for odd r, new then old for
# even r, so neither side always runs first), one run at a time. Per run it
# appends one line to OUTDIR/runs.tsv: task, side, run, 1-min load average
# at the start, wall, user and sys seconds and peak RSS (/usr/bin/time), and
# the stage times of table.json (`timings_s`: generate, kinematic, search,
# table, total). Each run's table stays in OUTDIR/<side>/<task>/ (the last
# run's), for diff_tables-style comparison. Summarise with
# `scripts/interleave_summary.py OUTDIR/runs.tsv` (medians and ratios).
set -u
[ $# -ge 5 ] || { echo "usage: $0 OLD NEW REPEAT OUTDIR TASK..." >&2; exit 2; }
old=$1; new=$2; rep=$3; out=$4; shift 4
mkdir -p "$out"
tsv="$out/runs.tsv"
[ -s "$tsv" ] || printf 'task\tside\trun\tload1\twall_s\tuser_s\tsys_s\trss_kb\tgenerate_s\tkinematic_s\tsearch_s\ttable_s\ttotal_s\n' > "$tsv"
for r in $(seq 1 "$rep"); do
  order="old new"; [ $((r % 2)) -eq 0 ] && order="new old"
  for t in "$@"; do
    n=$(basename "$t" .toml)
    for side in $order; do
      bin=$old; [ "$side" = new ] && bin=$new
      load=$(cut -d' ' -f1 /proc/loadavg)
      dir="$out/$side/$n"
      tf="$out/$n.$side.$r.time"
      if ! /usr/bin/time -o "$tf" -f '%e %U %S %M' "$bin" solve "$t" --out "$dir" --quiet \
          > "$out/$n.$side.$r.log" 2>&1; then
        echo "$n $side run $r: solve failed (see $out/$n.$side.$r.log)" >&2
        continue
      fi
      read -r wall user sys rss < <(tail -1 "$tf")
      st=$(python3 -c 'import json,sys; t=json.load(open(sys.argv[1]))["timings_s"]; print("\t".join(str(t[k]) for k in ("generate","kinematic","search","table","total")))' "$dir/table.json")
      printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$n" "$side" "$r" "$load" "$wall" "$user" "$sys" "$rss" "$st" >> "$tsv"
      echo "$n $side run $r: load $load, wall $wall s, user $user s, sys $sys s, $rss KB"
    done
  done
done
