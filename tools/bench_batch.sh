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

# The speed issue's batch figures, whole process, one thread, specs that all differ:
# 400 single-motor cars (the pmsm-80kw drivetrain at 150 kW) on UDDS with ED, a different mass
# each (goal <= 150 us per simulation), 60 such cars with a different motor each and ICA
# (goal <= 5 ms each), and 60 two-drivetrain cars (quad-suv) with a different front motor each
# and ICA (a new two-axle map each).
: > "$dir/mass.jsonl"
i=0
while [ $i -lt 400 ]; do
    echo "{\"preset\": \"quad-suv\", \"cycle\": \"udds\", \"strategies\": [\"ED\"], \"rear\": {\"layout\": \"none\"}, \"front\": {\"layout\": \"axle\", \"drivetrain\": {\"preset\": \"pmsm-80kw\", \"motor\": {\"peak_power_w\": 150000, \"peak_torque_nm\": 300}}}, \"vehicle\": {\"mass_kg\": $((1500 + i))}}" >> "$dir/mass.jsonl"
    i=$((i + 1))
done
: > "$dir/motor.jsonl"
: > "$dir/motor2.jsonl"
i=0
while [ $i -lt 60 ]; do
    echo "{\"preset\": \"quad-suv\", \"cycle\": \"udds\", \"strategies\": [\"ICA\"], \"rear\": {\"layout\": \"none\"}, \"front\": {\"layout\": \"axle\", \"drivetrain\": {\"preset\": \"pmsm-80kw\", \"motor\": {\"peak_power_w\": $((120000 + 1000 * i)), \"peak_torque_nm\": 300}}}}" >> "$dir/motor.jsonl"
    echo "{\"preset\": \"quad-suv\", \"cycle\": \"udds\", \"strategies\": [\"ICA\"], \"front\": {\"drivetrain\": {\"preset\": \"pmsm-80kw\", \"motor\": {\"peak_power_w\": $((60000 + 500 * i))}}}}" >> "$dir/motor2.jsonl"
    i=$((i + 1))
done
for f in mass motor motor2; do
    t0=$(date +%s%N)
    "$evt" batch "$dir/$f.jsonl" --jobs 1 --out "$dir/$f.out" 2> "$dir/$f.err"
    t1=$(date +%s%N)
    n=$(wc -l < "$dir/$f.jsonl")
    us=$(( (t1 - t0) / 1000 / n ))
    case $f in
    mass) goal="goal <= 150 us"; what="400 single-motor cars differing in mass, UDDS, ED" ;;
    motor) goal="goal <= 5000 us"; what="60 single-motor cars with a new motor each, UDDS, ICA" ;;
    *) goal="a new PMSM and a new two-axle map each: the map's goal alone is 5 ms"; what="60 quad-suv with a new front motor each, UDDS, ICA" ;;
    esac
    echo "batch, 1 thread, whole process: $what: $us us per simulation ($goal); $(tail -1 "$dir/$f.err" | sed 's/.*(\(.*\))/\1/')"
done

# How the cost grows: with the number of specs (the process and the one motor build are paid
# once, then each simulation costs the same) and with the cycle's length (a fixed part per
# simulation: decoding, the result and its JSON; then a cost per step). The acceptance's
# single-motor car, a different mass each, ED, one thread, whole process.
spec() { # spec MASS CYCLE
    echo "{\"name\": \"bolt\", \"cycle\": \"$2\", \"strategies\": [\"ED\"], \"vehicle\": {\"mass_kg\": $1, \"wheel_radius_m\": 0.336, \"wheelbase_m\": 2.6, \"cg_to_front_m\": 1.1, \"cg_height_m\": 0.55, \"drag_coefficient\": 0.29, \"frontal_area_m2\": 2.845, \"rolling_resistance\": 0.0073, \"wheel_inertia_kgm2\": 0.815, \"aux_power_w\": 250}, \"front\": {\"layout\": \"axle\", \"drivetrain\": {\"preset\": \"pmsm-80kw\", \"motor\": {\"peak_power_w\": 150000, \"peak_torque_nm\": 360, \"max_speed_rpm\": 8810}, \"gearbox\": {\"ratio\": 7.05}}}, \"rear\": {\"layout\": \"none\"}}"
}
timed() { # timed FILE: microseconds per line of FILE through evtorque batch --jobs 1
    t0=$(date +%s%N)
    "$evt" batch "$1" --jobs 1 --out "$1.out" 2> /dev/null
    t1=$(date +%s%N)
    echo $(( (t1 - t0) / 1000 / $(wc -l < "$1") ))
}
line="scaling, specs (UDDS):"
for n in 1 10 100 400; do
    : > "$dir/n.jsonl"
    i=0
    while [ $i -lt $n ]; do
        spec $((1700 + i)) udds >> "$dir/n.jsonl"
        i=$((i + 1))
    done
    line="$line $n: $(timed "$dir/n.jsonl") us/sim,"
done
echo "${line%,}"
line="scaling, cycles (100 specs each; steps in brackets):"
for c in us06:600 hwfet:765 udds:1369 wltc_class3b:1800; do
    : > "$dir/c.jsonl"
    i=0
    while [ $i -lt 100 ]; do
        spec $((1700 + i)) "${c%%:*}" >> "$dir/c.jsonl"
        i=$((i + 1))
    done
    line="$line ${c%%:*} [${c##*:}] $(timed "$dir/c.jsonl") us/sim,"
done
echo "${line%,}"
