#!/bin/sh
# Load and soak (make soak): evtorqued on a loopback port with a fresh database, a 20 s warm-up
# at the same concurrency, then wrk at 64 connections for SECONDS (default 60) on a mixed
# workload; prints the answers by status, latency percentiles and the daemon's RSS, sampled
# every 10 s, and idle (queue drained) before and after the soak.
# Usage: tools/soak.sh EVTORQUED [SECONDS]
set -eu
for tool in wrk curl; do
    command -v $tool >/dev/null 2>&1 || { echo "soak: needs $tool (apt-get install -y wrk curl)" >&2; exit 1; }
done
evd=$1
secs=${2:-60}
dir=$(mktemp -d)
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
"$evd" --bind 127.0.0.1 --port "$port" --db "$dir/soak.db" --workers 2 2>"$dir/log" &
pid=$!
trap 'kill $pid 2>/dev/null; rm -rf "$dir"' EXIT
for _ in $(seq 100); do
    curl -sf "http://127.0.0.1:$port/api/v1/health" >/dev/null 2>&1 && break
    sleep 0.1
done
rss() { awk '/^VmRSS/ {print $2}' "/proc/$pid/status"; }
# Idle again: wait until the queue of abandoned requests has drained (at most 60 s), then 2 s
# for the workers' last answers, so "before" and "after" compare the daemon in the same state.
settle() {
    for _ in $(seq 120); do
        depth=$(curl -s "http://127.0.0.1:$port/metrics" | awk '/^evtorque_queue_depth/ {print $2}')
        [ "$depth" = 0 ] && break
        sleep 0.5
    done
    sleep 2
}
here=$(dirname "$0")
# Warm-up: two 10 s runs at the soak's concurrency; the second starts, like the soak, with the
# queue still full of the first run's abandoned requests, so the 503 path is warm too.
for run in 1 2; do
    echo "warm-up $run: 10 s, 64 connections"
    wrk -t2 -c64 -d10s --timeout 10s -s "$here/soak.lua" "http://127.0.0.1:$port" | grep -E "answers|Requests/sec"
done
settle
before=$(rss)
echo "soak: ${secs} s, 64 connections"
(while sleep 10; do echo "  RSS $(rss) KiB"; done) &
sampler=$!
wrk -t2 -c64 -d"${secs}s" --timeout 10s -s "$here/soak.lua" "http://127.0.0.1:$port" | grep -E "answers|Requests/sec"
kill $sampler
loaded=$(rss)
settle
after=$(rss)
echo "RSS idle after warm-up ${before} KiB; at the end of the soak ${loaded} KiB, idle after it ${after} KiB: growth $((after - before)) KiB"
curl -s "http://127.0.0.1:$port/metrics" | grep -E "^evtorque_(cache_(hits|misses)_total|budget_timeouts_total|queue_depth)"
jobs=$(python3 -c "import sqlite3, sys; c = sqlite3.connect(sys.argv[1]); print(*c.execute(\"SELECT status, COUNT(*) FROM jobs GROUP BY status\").fetchall())" "$dir/soak.db")
echo "jobs by status: $jobs"
