#!/bin/sh
# bench_batch.sh EVTORQUE - batch throughput: 40 specs (both presets, five strategies, WLTC
# class 3b, a different mass each) through `evtorque batch --jobs 2`, specs per second.
set -eu
evt=$1
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
i=0
while [ $i -lt 40 ]; do
    p=quad-suv
    [ $((i % 2)) -eq 1 ] && p=model3-awd
    echo "{\"preset\": \"$p\", \"vehicle\": {\"payload_kg\": $i}}" >> "$dir/in.jsonl"
    i=$((i + 1))
done
"$evt" batch "$dir/in.jsonl" --jobs 2 --out "$dir/out.jsonl" 2>&1 | sed 's/^/batch throughput, --jobs 2: /'
