#!/usr/bin/env bash
# DBSPlan — BSD 3-Clause licence, see LICENSE.
# Builds the libFuzzer targets (clang, build-fuzz/) and runs each for a
# bounded time, then the case-parser fuzzer on the normal build; called by
# `./dbsplan fuzz [SECONDS]` and `./dbsplan test --sanitize`. A crash, a
# sanitizer report, a leak, a hang (> 10 s on one input) or an allocation
# above 1 GiB is a finding: libFuzzer saves the input under
# build-fuzz/artifacts/ and the run fails. Every finding becomes a
# regression case in Testing/Python/test_malformed_inputs.py (or
# test_reliability.py) once fixed. Prints one line per target:
#   fuzz NAME executions N seconds S findings F
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
SECONDS_PER_TARGET="${1:-60}"
PYTHON="${2:-/usr/bin/python3}"
FUZZ_BUILD="${DBSPLAN_FUZZ_BUILD_DIR:-$ROOT/build-fuzz}"
unset CMAKE_CXX_COMPILER_LAUNCHER CMAKE_C_COMPILER_LAUNCHER
if [ ! -f "$FUZZ_BUILD/build.ninja" ]; then
  cmake -S "$ROOT/Testing/Fuzz" -B "$FUZZ_BUILD" -G Ninja \
    -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_C_COMPILER=clang-14 >/dev/null || exit 2
fi
cmake --build "$FUZZ_BUILD" || exit 2
mkdir -p "$FUZZ_BUILD/artifacts" "$FUZZ_BUILD/Temporary"
status=0
# First the C++ tests of the readers, the writer and the diffusion filter,
# built with the same sanitizers (CMakeLists.txt here): leaks checked.
for test in TestMalformedInputs TestImageIO TestAnisotropicDiffusion; do
  if ASAN_OPTIONS="detect_leaks=1:fast_unwind_on_malloc=0:allocator_may_return_null=1:max_allocation_size_mb=4096" \
    LSAN_OPTIONS="suppressions=$ROOT/Testing/Sanitizers/lsan.supp:print_suppressions=0" \
    UBSAN_OPTIONS="print_stacktrace=1" \
    "$FUZZ_BUILD/sanitized_$test" "$FUZZ_BUILD/Temporary" >"$FUZZ_BUILD/sanitized_$test.log" 2>&1; then
    printf 'sanitized %s passed\n' "$test"
  else
    status=1
    printf 'sanitized %s FAILED (see %s)\n' "$test" "$FUZZ_BUILD/sanitized_$test.log"
    grep -m3 -E "ERROR: |SUMMARY: |runtime error|check failed" "$FUZZ_BUILD/sanitized_$test.log" >&2 || true
  fi
done
for name in nifti nrrd vti medit; do
  work="$FUZZ_BUILD/corpus-$name"
  mkdir -p "$work"
  log="$FUZZ_BUILD/fuzz_$name.log"
  # The working corpus grows between runs; the seeds are the committed files.
  # UBSan reports are fatal (-fno-sanitize-recover); leaks are reported at exit.
  ASAN_OPTIONS="detect_leaks=1:allocator_may_return_null=1:fast_unwind_on_malloc=0" \
  LSAN_OPTIONS="suppressions=$ROOT/Testing/Sanitizers/lsan.supp:print_suppressions=0" \
  UBSAN_OPTIONS="print_stacktrace=1" \
  "$FUZZ_BUILD/fuzz_$name" -max_total_time="$SECONDS_PER_TARGET" -timeout=10 \
    -rss_limit_mb=2048 -malloc_limit_mb=1024 -max_len=8192 -seed=18 -print_final_stats=1 \
    -artifact_prefix="$FUZZ_BUILD/artifacts/$name-" \
    "$work" "$ROOT/Testing/Fuzz/corpus/$name" >"$log" 2>&1
  rc=$?
  runs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)"
  secs="$(sed -n 's/^stat::total_time_in_seconds: *//p' "$log" 2>/dev/null | tail -1)"
  [ -n "$secs" ] || secs="$SECONDS_PER_TARGET"
  findings=0
  if [ "$rc" -ne 0 ]; then
    findings=1
    status=1
    printf 'fuzz %s: FINDING (exit %s), see %s and %s/artifacts/\n' "$name" "$rc" "$log" "$FUZZ_BUILD" >&2
    grep -m3 -E "ERROR: |SUMMARY: |runtime error" "$log" >&2 || true
  fi
  printf 'fuzz %s executions %s seconds %s findings %s\n' "$name" "${runs:-0}" "$secs" "$findings"
done
# The case parser (Python): the package of the build the caller names.
# Under `test --sanitize` the package is instrumented: the runtimes are preloaded
# into the (uninstrumented) interpreter, leak checks off there (CPython).
if [ -n "${DBSPLAN_FUZZ_PYTHON_PRELOAD:-}" ]; then
  LD_PRELOAD="$DBSPLAN_FUZZ_PYTHON_PRELOAD" ASAN_OPTIONS="detect_leaks=0" \
    UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1" \
    "$PYTHON" "$ROOT/Testing/Fuzz/fuzz_case.py" --seconds "$SECONDS_PER_TARGET" \
    --artifacts "$FUZZ_BUILD/artifacts" || status=1
else
  "$PYTHON" "$ROOT/Testing/Fuzz/fuzz_case.py" --seconds "$SECONDS_PER_TARGET" \
    --artifacts "$FUZZ_BUILD/artifacts" || status=1
fi
exit $status
