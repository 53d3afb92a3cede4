#!/bin/sh
# make check, last: the executable built for this processor and optimised at link time (the
# default build, $1) and one built for any processor of the architecture without link-time
# optimisation (make ARCH= LTO=, into build/portable/) give the same results, as README.md
# says: every operation is rounded as written (-ffp-contract=off), whatever the instructions.
# On the nominal step (its steady state and first cycles) and the single fired cylinder: the
# per-cycle reports byte for byte, and the integrator's accepted and rejected steps and RHS
# evaluations (one bit that differs anywhere moves a step-size decision sooner or later).
set -eu
cd "$(dirname "$0")/.."
fast=$1
portable=build/portable/tdsim
"${MAKE:-make}" -s --no-print-directory BUILD=build/portable ARCH= LTO= "$portable" >/dev/null
out=build/same_results
rm -rf "$out"
n=0
for c in "cases/load_step_10_75.ini 4" "cases/single_cylinder_fired.ini 3"; do
  set -- $c
  case_file=$1
  cycles=$2
  for b in fast portable; do
    eval exe=\$$b
    "$exe" run "$case_file" --set run.until_periodic=false --set run.cycles="$cycles" \
      --no-plots --quiet --out "$out/$n-$b" >/dev/null
    "$exe" bench "$case_file" --cycles "$cycles" --steps | grep '^steps of' >"$out/$n-$b/steps"
  done
  for f in cycles.csv steps; do
    if ! cmp -s "$out/$n-fast/$f" "$out/$n-portable/$f"; then
      echo "FAIL same results: $case_file: $f differs between $fast and $portable ($out/$n-*/$f)"
      exit 1
    fi
  done
  n=$((n + 1))
done
echo "PASS same results: $fast and $portable agree ($n cases: per-cycle reports, steps and RHS evaluations)"
