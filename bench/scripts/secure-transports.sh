#!/bin/bash
# Lockstep fig2-example1 (8 agents) through a router: `tcp` (plain), `secure` (user/password
# and ACL over tcp), `tls` and `quic` (the same plus mutual TLS). Prints mode, ticks, ticks/s,
# verdict. Needs `cargo build --release`. usage: secure-transports.sh MODE PORT STEPS
set -e
B=${BIN:-$(cd "$(dirname "$0")/../.." && pwd)/target/release}
MODE=$1; PORT=$2; STEPS=$3; N=8
D=${TMPDIR:-/tmp}/enclose-secure-bench/$MODE; rm -rf $D; mkdir -p $D
sed "s/steps = 2000/steps = $STEPS/" $(dirname "$B")/../configs/fig2-example1.toml > $D/run.toml
SW=tls$MODE$$
case $MODE in
  tcp) EP=tcp/127.0.0.1:$PORT
       $B/enclose router --listen $EP > $D/router.log 2>&1 & R=$!
       Z() { echo "--connect $EP"; } ;;
  secure) $B/enclose secure-config --agents $N --swarm $SW --endpoint tcp/127.0.0.1:$PORT --out $D/cfg > /dev/null
       (cd $D/cfg && exec $B/enclose router --zenoh-config router.json5 > ../router.log 2>&1) & R=$!
       Z() { echo "--zenoh-config $D/cfg/$1.json5"; } ;;
  tls|quic) $B/enclose secure-config --agents $N --swarm $SW --tls --endpoint $MODE/127.0.0.1:$PORT --out $D/cfg > /dev/null
       (cd $D/cfg && exec $B/enclose router --zenoh-config router.json5 > ../router.log 2>&1) & R=$!
       Z() { echo "--zenoh-config $D/cfg/$1.json5"; } ;;
esac
sleep 1
$B/enclose-world $D/run.toml --swarm $SW $(Z world) --out $D/out > $D/world.log 2>&1 & W=$!
for k in $(seq 0 $((N-1))); do $B/enclose-agent --id $k --swarm $SW $(Z agent-$k) > $D/agent-$k.log 2>&1 & done
$B/enclose-monitor --swarm $SW $(Z monitor) --out $D/out --record none > $D/monitor.log 2>&1 || true
wait $W || true
kill $R 2>/dev/null; wait $R 2>/dev/null || true
python3 -c "import json;w=json.load(open('$D/out/world.json'));r=json.load(open('$D/out/report.json'));print('$MODE', w['ticks'], round(w['ticks_per_sec'],1), r['verdict'])"
