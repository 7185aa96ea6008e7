#!/bin/sh
# pgo_train.sh EVTORQUE PROFILE_DIR - the training run of a profile-guided build (make build,
# docs/performance.md): an instrumented evtorque runs a mix of what users run, and its counts go
# to PROFILE_DIR, where the optimised build reads them. Every spec differs (mass, motor, cycle,
# strategies), single- and two-drivetrain cars, the three motor technologies, both models, the
# map strategies and OPT; no figure of any benchmark is read here, and the mix changes no
# result: the compiler only learns which branches and calls are hot.
# CMake runs it when a source or this mix changed; it writes PROFILE_DIR/.trained when done.
set -eu
evt=$1
prof=$2
stamp="$prof/.trained"
rm -rf "$prof"
mkdir -p "$prof"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT

# single-drivetrain cars: a different mass each, four cycles, rear- or front-driven
i=0
while [ $i -lt 160 ]; do
    case $((i % 4)) in
    0) c=udds ;;
    1) c=wltc_class3b ;;
    2) c=hwfet ;;
    *) c=us06 ;;
    esac
    if [ $((i % 2)) -eq 0 ]; then
        axles="\"front\": {\"layout\": \"axle\", \"drivetrain\": {\"preset\": \"pmsm-80kw\", \"motor\": {\"peak_power_w\": 150000, \"peak_torque_nm\": 300}}}, \"rear\": {\"layout\": \"none\"}"
    else
        axles="\"front\": {\"layout\": \"none\"}, \"rear\": {\"layout\": \"axle\", \"drivetrain\": {\"preset\": \"pmsm-80kw\"}}"
    fi
    echo "{\"preset\": \"quad-suv\", \"cycle\": \"$c\", \"strategies\": [\"ED\"], $axles, \"vehicle\": {\"mass_kg\": $((1500 + 3 * i))}}" >> "$dir/train.jsonl"
    i=$((i + 1))
done
# two-drivetrain cars, the map strategies, a different payload each
i=0
while [ $i -lt 40 ]; do
    case $((i % 3)) in
    0) p=quad-suv ;;
    1) p=model3-awd ;;
    *) p=ioniq5-awd ;;
    esac
    echo "{\"preset\": \"$p\", \"strategies\": [\"ED\", \"SA\", \"CA\", \"ICA\"], \"vehicle\": {\"payload_kg\": $i}}" >> "$dir/train.jsonl"
    i=$((i + 1))
done
# a new motor (and map) each, on one axle and on two; OPT, the forward model (at 0.1 s: at its
# default 0.01 s one UDDS run is 137 000 steps, and six of them outweighed every other spec's
# steps three to one in the counts, which then put the backward model's inlining after the
# forward model's), the other motor technologies
i=0
while [ $i -lt 12 ]; do
    echo "{\"preset\": \"quad-suv\", \"cycle\": \"hwfet\", \"strategies\": [\"ICA\"], \"rear\": {\"layout\": \"none\"}, \"front\": {\"layout\": \"axle\", \"drivetrain\": {\"preset\": \"pmsm-80kw\", \"motor\": {\"peak_power_w\": $((90000 + 7000 * i)), \"peak_torque_nm\": $((250 + 5 * i))}}}}" >> "$dir/train.jsonl"
    i=$((i + 1))
done
i=0
while [ $i -lt 6 ]; do
    echo "{\"preset\": \"quad-suv\", \"cycle\": \"udds\", \"strategies\": [\"ICA\"], \"front\": {\"drivetrain\": {\"preset\": \"pmsm-80kw\", \"motor\": {\"peak_power_w\": $((60000 + 5000 * i))}}}}" >> "$dir/train.jsonl"
    echo "{\"preset\": \"quad-suv\", \"cycle\": \"us06\", \"strategies\": [\"OPT\"], \"vehicle\": {\"payload_kg\": $((10 * i))}}" >> "$dir/train.jsonl"
    echo "{\"preset\": \"quad-suv\", \"cycle\": \"udds\", \"strategies\": [\"ED\", \"CA\"], \"options\": {\"model\": \"forward\", \"dt_s\": 0.1}, \"vehicle\": {\"payload_kg\": $((10 * i))}}" >> "$dir/train.jsonl"
    i=$((i + 1))
done
for t in im-80kw srm-80kw; do
    echo "{\"preset\": \"quad-suv\", \"cycle\": \"udds\", \"strategies\": [\"ED\", \"SA\"], \"front\": {\"drivetrain\": {\"preset\": \"$t\"}}}" >> "$dir/train.jsonl"
done
"$evt" batch "$dir/train.jsonl" --jobs 1 --out "$dir/train.out" > /dev/null 2> "$dir/train.err" || {
    echo "pgo_train: the training batch failed (a spec's error or a crash of the instrumented" \
        "evtorque; build with -DEVTORQUE_PGO=OFF to look at it without the training):" >&2
    tail -5 "$dir/train.err" >&2
    grep -m 3 '"error"' "$dir/train.out" >&2 2> /dev/null || true
    exit 1
}
"$evt" perf examples/custom-rwd.json > /dev/null
touch "$stamp"
