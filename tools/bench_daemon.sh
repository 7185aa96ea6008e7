#!/bin/sh
# bench_daemon.sh EVTORQUED - the speed issue's daemon figure: evtorqued --workers 2 under
# wrk -t2 -c16 for 5 s on 127.0.0.1, every request a different vehicle mass (quad-suv, WLTC
# class 3b, ED SA CA ICA), so no answer comes from a stored result; requests/s, p99 and the
# daemon's peak RSS beside their goals. Skipped (with a line saying so) without wrk or curl.
set -eu
bin=$1
for tool in wrk curl; do
    if ! command -v $tool > /dev/null 2>&1; then
        echo "daemon benchmark skipped: $tool is not installed"
        exit 0
    fi
done
dir=$(mktemp -d)
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])' 2> /dev/null || echo 18093)
"$bin" --bind 127.0.0.1 --port "$port" --workers 2 --db "$dir/db" > /dev/null 2>&1 &
pid=$!
trap 'kill $pid 2> /dev/null; rm -rf "$dir"' EXIT
base="http://127.0.0.1:$port"
i=0
until curl -s -o /dev/null "$base/api/v1/health"; do
    i=$((i + 1))
    [ $i -gt 100 ] && { echo "daemon benchmark: evtorqued did not answer"; exit 1; }
    sleep 0.1
done
body='{"preset": "quad-suv", "vehicle": {"mass_kg": 2250.0}, "strategies": ["ED", "SA", "CA", "ICA"]}'
# the one cold request: the drivetrain models and the maps are built here, once
curl -s -o /dev/null -X POST -H 'Content-Type: application/json' -d "$body" "$base/api/v1/simulate"
cat > "$dir/vary.lua" << LUA
local n = 0
local body = [[$body]]
request = function()
  n = n + 1
  local b = body:gsub("2250.0", string.format("%.3f", 2000 + (n % 100000) * 0.004))
  return wrk.format("POST", nil, {["Content-Type"] = "application/json"}, b)
end
LUA
wrk -t2 -c16 -d5s --latency -s "$dir/vary.lua" "$base/api/v1/simulate" > "$dir/wrk.out"
rps=$(sed -n 's/^Requests\/sec: *\([0-9.]*\).*/\1/p' "$dir/wrk.out")
p99=$(sed -n 's/^ *99% *\([0-9.]*[a-z]*\).*/\1/p' "$dir/wrk.out")
rss=$(sed -n "s/^VmHWM:[[:space:]]*\([0-9]*\) kB/\1/p" "/proc/$pid/status" 2> /dev/null || echo 0)
non2xx=$(sed -n 's/^ *Non-2xx or 3xx responses: *\([0-9]*\)/\1/p' "$dir/wrk.out")
echo "daemon, 2 workers, wrk -t2 -c16 5 s, quad-suv WLTC 3b ED SA CA ICA, a new mass each: $rps requests/s (goal >= 2000), p99 $p99 (goal <= 15 ms), peak RSS $((rss / 1024)) MB (goal <= 64 MB)${non2xx:+; $non2xx non-2xx answers}"
