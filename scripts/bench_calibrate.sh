#!/bin/sh
# The three calibration benchmarks of tdsim calibrate on the shipped test-bed data
# (data/testbed/), each on 2 threads from the engine file's constants (targets on 2 cores):
#   friction c1..c6 from the full- and part-load points       cases/calibrate_friction.ini    2 min
#   the governor's a1..a5 from the two load steps              cases/calibrate_governor.ini    5 min
#   K1, K2, the activation temperature and Annand's a from
#   three fired pressure traces                                cases/calibrate_combustion.ini  2 min
# Each prints its wall time, its evaluations (and the Jacobian's), the model runs, and
# tdsim calibrate's summary (the fitted values with their standard errors, the warnings).
# Used by `make bench-calibrate`.  Not a test: nothing fails on time.
set -eu
T=${TDSIM_BIN:-build/tdsim}
W=build/bench_calibrate
rm -rf "$W" && mkdir -p "$W"
cpu=$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -n 1)
echo "tdsim calibrate benchmarks: $(nproc) cores ($cpu), -j 2, load average $(cut -d' ' -f1 /proc/loadavg)"
for b in "friction:c1-c6 from the full- and part-load points:120" \
         "governor:a1-a5 from the two load steps:300" \
         "combustion:K1, K2, activation temperature, Annand's a from three traces:120"; do
    name=${b%%:*}; rest=${b#*:}; what=${rest%:*}; target=${rest##*:}
    start=$(date +%s.%N)
    "$T" calibrate "cases/calibrate_$name.ini" -j 2 --no-plots --quiet --out "$W/$name" \
        > "$W/$name.out" 2> "$W/$name.err" || { cat "$W/$name.err"; exit 1; }
    end=$(date +%s.%N)
    secs=$(echo "$end $start" | awk '{printf "%.1f", $1 - $2}')
    evals=$(sed -n 's/^evaluations: \([0-9]*\) (+\([0-9]*\) for the Jacobian).*/\1 + \2/p' "$W/$name.out")
    echo
    echo "== $name: $what: $secs s for $evals evaluations (target $target s)"
    cat "$W/$name.out"
done
