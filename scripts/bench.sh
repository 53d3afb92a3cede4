#!/bin/sh
# make bench: the speed targets of tdsim, measured in one run on this machine.
#   1. the nominal load step end to end (steady state included, no reports) against the former
#      default (ARKODE bs3, rtol 1e-4, atol 1e-6 of the scales, steady tolerance 1e-4) in the same
#      process, and its per-cycle outputs against a 1/16 deg RK4 reference;
#   2. the single-cylinder fired case: cycles per second;
#   3. the steady state cold, warm (from a neighbouring speed) and by plain relaxation;
#   4. a sweep on 1 and on 2 threads, and two 1-thread runs of it at once (what the machine's
#      two cores give two independent processes);
#   5. memory at 100 and at 1000 cycles.
set -eu
cd "$(dirname "$0")/.."
T=build/tdsim
OLD="solver.method=bs3;solver.rtol=1e-4;solver.atol_scale=1e-6;steady.tol=1e-4"
echo "== 1. nominal load step (cases/load_step_10_75.ini), against the former default"
$T bench cases/load_step_10_75.ini --reference --baseline "$OLD" --warm-from operating.speed_rpm=1150
echo
echo "== 2. single cylinder, fired (cases/single_cylinder_fired.ini)"
out=$($T bench cases/single_cylinder_fired.ini --cycles 200)
echo "$out" | grep '^this:'
echo "$out" | awk '/ms per engine cycle/ {
    for (i = 1; i <= NF; i++) if ($(i+1) == "ms") { printf "%.0f cycles per second\n", 1000 / $i; exit } }'
echo
echo "== 4. a sweep of four like variants (the nominal step, aftercooler b1 0.45-0.6) on 1 and 2 threads, and two 1-thread runs at once"
mkdir -p build
cat > build/bench_sweep.ini <<INI
include = ../cases/load_step_10_75.ini
[sweep]
key = aftercooler.b1
values = 0.45, 0.5, 0.55, 0.6
INI
now() { date +%s.%N; }
t0=$(now); $T sweep build/bench_sweep.ini -j 1 --no-plots --quiet --out build/bench_sweep1 >/dev/null
t1=$(now); $T sweep build/bench_sweep.ini -j 2 --no-plots --quiet --out build/bench_sweep2 >/dev/null
t2=$(now)
# what the machine itself gives two independent processes: two 1-thread sweeps at once against
# one alone (two vCPUs that share a physical core give far less than 2 x to any code)
$T sweep build/bench_sweep.ini -j 1 --no-plots --quiet --out build/bench_sweep3 >/dev/null &
p3=$!
trap 'kill "$p3" 2>/dev/null' EXIT # a failing run here leaves no sweep behind
$T sweep build/bench_sweep.ini -j 1 --no-plots --quiet --out build/bench_sweep4 >/dev/null
wait "$p3"
trap - EXIT
t3=$(now)
awk -v a="$t0" -v b="$t1" -v c="$t2" -v d="$t3" 'BEGIN { printf "1 thread %.2f s, 2 threads %.2f s: %.2f x (two 1-thread runs at once %.2f s: the machine gives two processes %.2f x)\n", b - a, c - b, (b - a) / (c - b), d - c, 2 * (b - a) / (d - c) }'
echo
echo "== 5. memory against cycles"
for n in 100 1000; do
  printf "%5d cycles: " "$n"; $T bench cases/load_step_10_75.ini --cycles "$n" | grep "peak memory"
done
