#!/usr/bin/env bash
# Coverage-guided fuzzing of graspsynth's input readers with cargo-afl
# (AFL++, stable toolchain). Not part of the test suite.
#
#   scripts/fuzz.sh TARGET [SECONDS]     TARGET: urdf stl obj task table; default 600 s
#
# Needs `cargo install cargo-afl` once (it builds AFL++). Builds fuzz/
# (its own workspace, instrumented) and runs afl-fuzz for SECONDS on seeds
# from the project's own files (robots/, objects/, tasks/, a table.json it
# solves) plus the kept regression inputs. Findings land in
# fuzz/out/TARGET/default/{crashes,hangs}; keep each fixed crash input as
# tests/fuzz_regressions/TARGET/<name> (tests/fuzz_regressions.rs replays
# them through the same entry points, fuzz/src/entry.rs). Prints execs/s.
#
# All five targets at once on a 2-core machine (each afl-fuzz otherwise
# wants a free core of its own):
#   for t in urdf stl obj task table; do AFL_NO_AFFINITY=1 scripts/fuzz.sh $t 600 & done; wait
# Build note: cargo-afl builds with debug assertions and overflow checks on,
# so an arithmetic overflow that wraps silently in release builds is a
# crash here (the first finding, tests/fuzz_regressions/task/grid_step_*).
set -euo pipefail
target=${1:?usage: scripts/fuzz.sh urdf|stl|obj|task|table [SECONDS]}
secs=${2:-600}
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root/fuzz"
cargo afl build --release --bin "$target"
seeds="$root/fuzz/seeds/$target"
rm -rf "$seeds"; mkdir -p "$seeds"
case $target in
  urdf)  cp "$root"/robots/*.urdf "$seeds"/ ;;
  stl)   for f in "$root"/objects/*.stl; do head -c 65536 "$f" > "$seeds/$(basename "$f")"; done
         printf 'solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n' > "$seeds/ascii.stl" ;;
  obj)   printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n' > "$seeds/tet.obj" ;;
  task)  cp "$root"/tasks/*.toml "$seeds"/ ;;
  table) (cd "$root" && cargo run --release -q -p graspsynth -- solve tasks/paper_case1.toml --quiet --top 2 --out "$root/fuzz/seeds/.solve" >/dev/null)
         cp "$root/fuzz/seeds/.solve/table.json" "$seeds/" ;;
  *) echo "unknown target $target"; exit 2 ;;
esac
cp "$root/tests/fuzz_regressions/$target"/* "$seeds"/ 2>/dev/null || true
out="$root/fuzz/out/$target"
mkdir -p "$out"
dict=()
[ "$target" = urdf ] && dict=(-x "$root/fuzz/dict/urdf.dict")
[ "$target" = task ] && dict=(-x "$root/fuzz/dict/task.dict")
AFL_SKIP_CPUFREQ=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 AFL_NO_UI=1 \
  cargo afl fuzz -V "$secs" -t 2000 "${dict[@]}" -i "$seeds" -o "$out" "target/release/$target" \
  > "$out/afl.log" 2>&1 || true
stats="$out/default/fuzzer_stats"
if [ -f "$stats" ]; then
  grep -E '^(run_time|execs_done|execs_per_sec|corpus_count|saved_crashes|saved_hangs|bitmap_cvg)' "$stats"
fi
ls "$out/default/crashes" "$out/default/hangs" 2>/dev/null | grep -v README || true
