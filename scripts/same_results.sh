#!/bin/sh
# make check, last: the executable built for this processor and optimised at link time (the
# default build, $1) and one built for any processor of the architecture without link-time
# optimisation (make ARCH= LTO=, into build/portable/) give the same results to the bit, as
# README.md says: ISO C keeps every operation's rounding whatever the instructions.  The nominal
# step's steady state and first cycles, and the single fired cylinder, per-cycle reports
# compared byte for byte.
set -eu
cd "$(dirname "$0")/.."
fast=$1
portable=build/portable/tdsim
make -s BUILD=build/portable ARCH= LTO= WERROR=1 "$portable" >/dev/null
out=build/same_results
rm -rf "$out"
n=0
for c in "cases/load_step_10_75.ini run.cycles=4" \
         "cases/single_cylinder_fired.ini run.until_periodic=false run.cycles=3"; do
  set -- $c
  case_file=$1
  shift
  sets=""
  for kv in "$@"; do sets="$sets --set $kv"; done
  for b in fast portable; do
    eval exe=\$$b
    # shellcheck disable=SC2086 # the --set options split on purpose
    "$exe" run "$case_file" $sets --no-plots --quiet --out "$out/$n-$b" >/dev/null
  done
  if ! cmp -s "$out/$n-fast/cycles.csv" "$out/$n-portable/cycles.csv"; then
    echo "FAIL same results: $case_file differs between $fast and $portable ($out/$n-*/cycles.csv)"
    exit 1
  fi
  n=$((n + 1))
done
echo "PASS same results: $fast and $portable agree to the bit ($n cases, cycles.csv)"
