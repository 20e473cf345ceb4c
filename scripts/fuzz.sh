#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz/ (clang, -fsanitize=fuzzer,address,undefined, in
# build-fuzz/) and fuzzes each for SECONDS (default 10) from its corpus tests/fuzz/corpus/<target>/,
# which holds every crash input found in our code so far; each run replays all of it first.
# New inputs go to build-fuzz/corpus/<target>/, findings to build-fuzz/artifacts/.
#
# Fuzzing goes on after a finding (fork mode), and every finding is replayed afterwards to see
# where it happened. Crashes and hangs inside TetGen (libtet) are expected: TetGen 1.5 asserts
# and loops on some inputs, which is why the add-on runs it in a child process (docs/hardening.md);
# they are counted and kept in build-fuzz/tetgen-findings/. Any other finding fails the run.
# FUZZ_SEED fixes libFuzzer's seed: test.sh sets it, so that a run's inputs do not depend on the
# clock and a new finding fails the stop that made it, not a later one by chance.
#   bash scripts/fuzz.sh [SECONDS] [TARGET...]     targets: tetrahedralize cage solver
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-10}"
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(tetrahedralize cage solver)

# -O1 with line tables only, as libFuzzer's own guidance and OSS-Fuzz build: the findings keep
# their files and lines, and the build (most of a short run's time) is shorter.
cmake -S tests/fuzz -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only -DNDEBUG" \
  -DCMAKE_CXX_COMPILER=clang++-14 >/dev/null
cmake --build build-fuzz --parallel "$(nproc)" --target "${targets[@]/#/fuzz_}"

# TetGen 1.5 leaks the mesh of a failed run on purpose (tests/sanitizers/lsan.supp says why).
export LSAN_OPTIONS="suppressions=$PWD/tests/sanitizers/lsan.supp"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=PASSIVE
hang=10  # seconds one input may take before it counts as a hang (they take milliseconds)
seed=()
[ -z "${FUZZ_SEED:-}" ] || seed=(-seed="$FUZZ_SEED")

# The first frame of a finding's stack that is neither libFuzzer, the sanitizers nor libc. A hang
# is replayed with a short limit, so that a slow input stops where it spends its time.
culprit() {
  "build-fuzz/fuzz_$1" -timeout=2 "$2" 2>&1 | grep -E '^ +#[0-9]+ 0x' |
    grep -vE '__sanitizer|fuzzer::|libc\.so|nptl/|signal/|stdlib/|assert/|libclang_rt' |
    head -n 1 || true
}

failed=0
for t in "${targets[@]}"; do
  rm -rf "build-fuzz/artifacts/$t"
  mkdir -p "build-fuzz/corpus/$t" "build-fuzz/artifacts/$t" "build-fuzz/tetgen-findings/$t"
  log="build-fuzz/fuzz_$t.log"
  # Every corpus input first, each once (a short fuzzing run need not get through them all):
  # the crash inputs kept there are regression tests.
  if ! "build-fuzz/fuzz_$t" -runs=0 -timeout="$hang" -rss_limit_mb=2560 "tests/fuzz/corpus/$t" \
      >"build-fuzz/replay_$t.log" 2>&1; then
    tail -n 40 "build-fuzz/replay_$t.log"
    echo "fuzz: $t: an input of tests/fuzz/corpus/$t fails again (build-fuzz/replay_$t.log)" >&2
    exit 1
  fi
  "build-fuzz/fuzz_$t" "${seed[@]}" -fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1 \
    -max_total_time="$seconds" -timeout="$hang" -rss_limit_mb=2560 -max_len=4096 \
    -artifact_prefix="build-fuzz/artifacts/$t/" "build-fuzz/corpus/$t" "tests/fuzz/corpus/$t" \
    >"$log" 2>&1 || true
  runs="$(grep -oE '^#[0-9]+' "$log" | tail -n 1 | tr -d '#')"
  ours=0 tetgen=0 slow=0
  for finding in "build-fuzz/artifacts/$t"/*; do
    [ -e "$finding" ] || continue
    frame="$(culprit "$t" "$finding")"
    if [[ "$frame" == *libtet.so* ]]; then
      tetgen=$((tetgen + 1))
      cp "$finding" "build-fuzz/tetgen-findings/$t/"
    elif [ -z "$frame" ] && [[ "$(basename "$finding")" == timeout-* ]]; then
      slow=$((slow + 1))  # over the limit only on a loaded machine: done within 2 s on replay
    else
      ours=$((ours + 1))
      echo "fuzz: $t: $(basename "$finding") ends in: ${frame:-no stack (see $log)}" >&2
    fi
  done
  echo "fuzz: $t: ${runs:-0} executions in $seconds s; corpus $(ls "build-fuzz/corpus/$t" | wc -l)" \
       "+ $(ls "tests/fuzz/corpus/$t" | wc -l) seeds; findings: $tetgen inside TetGen, $ours in our" \
       "code, $slow slow only under load"
  [ "$ours" -eq 0 ] || failed=1
done
[ "$failed" -eq 0 ] || { echo "fuzz: findings in our code: inputs in build-fuzz/artifacts/" >&2; exit 1; }
