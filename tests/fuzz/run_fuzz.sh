#!/usr/bin/env bash
# Runs one libFuzzer target from its seed corpus (tests/fuzz/corpus/NAME) plus a work corpus
# WORK/NAME (new inputs are kept there; FUZZ_FRESH=1 empties it first), crash inputs go to
# WORK/NAME-crash-* (leak-*, timeout-*, oom-*). Prints the final status line (executions,
# coverage "cov", features "ft", corpus) and stats. Fails on any finding.
#
#   tests/fuzz/run_fuzz.sh BINARY NAME WORK [libFuzzer flags: -max_total_time=S | -runs=N ...]
set -euo pipefail
bin=$1 name=$2 work=$3
shift 3
here=$(cd "$(dirname "$0")" && pwd)
[ "${FUZZ_FRESH:-0}" = 1 ] && rm -rf "${work:?}/$name"
mkdir -p "$work/$name"
dict=()
[ -f "$here/$name.dict" ] && dict=(-dict="$here/$name.dict")
# Leaks are findings. The targets that run VTK unwind malloc stacks fully
# (fast_unwind_on_malloc=0, 4-10x slower) so that lsan.supp can match VTK's frames.
unwind=""
case "$name" in nifti|vtk|surface|points|hdf5|itk|vdb) unwind=":fast_unwind_on_malloc=0" ;; esac
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:allocator_may_return_null=1$unwind}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$here/lsan.supp:print_suppressions=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
log="$work/$name.log"
set +e
"$bin" -timeout=20 -rss_limit_mb=3072 -max_len=65536 -print_final_stats=1 \
  -artifact_prefix="$work/$name-" "${dict[@]}" "$@" "$work/$name" "$here/corpus/$name" >"$log" 2>&1
rc=$?
set -e
echo "fuzz $name: $(grep -E '^#[0-9]+[[:space:]]+DONE' "$log" | tail -1)"
grep -E '^stat::(number_of_executed_units|average_exec_per_sec|new_units_added|peak_rss_mb)' "$log" || true
if [ $rc -ne 0 ]; then
  echo "fuzz target $name failed (exit $rc); the input is $(ls -t "$work/$name"-* 2>/dev/null | head -1); its output:" >&2
  grep -v '^#[0-9]' "$log" | tail -80 >&2
  exit $rc
fi
