#!/usr/bin/env bash
# From the repository root: bench/profile/record.sh target/release 16 12000 /tmp/prof (BENCHMARKS.md, "Where a tick's CPU goes now").
# perf profile of a lockstep run of N agents: system-wide cpu-clock samples, per command and DSO.
# usage: record.sh BIN_DIR N STEPS OUT (it waits 4 s for the run to be under way, then samples 6 s)
set -euo pipefail
BIN=$1; N=$2; STEPS=$3; OUT=$4
mkdir -p $OUT
$BIN/enclose-bench --only lockstep --lockstep-n $N --steps $STEPS --pings 200 --out $OUT --keep > $OUT/bench.txt 2>$OUT/bench.err &
BP=$!
sleep 4
perf record -e cpu-clock -F 2000 -a -g -o $OUT/perf.data -- sleep 6 2> $OUT/perf.err
wait $BP
perf report -i $OUT/perf.data --no-children --sort comm --stdio 2>/dev/null | grep -v "^#" | grep -v "^$" | head -20 > $OUT/by-comm.txt
perf report -i $OUT/perf.data --no-children --sort comm,dso --stdio -g none 2>/dev/null | grep -v "^#" | grep -v "^$" | head -40 > $OUT/by-dso.txt
python3 "$(dirname "$0")/by_process.py" $OUT/perf.data > $OUT/by-process.txt
