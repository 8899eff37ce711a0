#!/bin/sh
# Writes every output of the real sessions in twelve-pos/tests/data (JSON, stdout,
# stderr, exports, report SVG) into DIR, with the accel-cal binary BIN, so that two
# builds can be compared byte for byte: `diff -r before/ after/`.
# Usage: scripts/real_outputs.sh BIN DIR
set -eu
bin=$(realpath "$1")
mkdir -p "$2"
out=$(realpath "$2")
data=$(realpath "$(dirname "$0")/../twelve-pos/tests/data")
ex=$(realpath "$(dirname "$0")/../examples/data")
cd "$out"
run() { # name, then the arguments
    name=$1
    shift
    "$bin" "$@" >"$name.stdout" 2>"$name.stderr" || echo "exit $?" >>"$name.stderr"
    sed -i "s#$data#DATA#g; s#$ex#EX#g" "$name.stdout" "$name.stderr"
}
for k in 0 1 2 3 4; do
    run imu$k log "$data/mpu9150-mikoff/imu$k.log" --rate 100 --gyro-columns 4,5,6 \
        --output imu$k.json --report imu$k.svg \
        --export imu-tk=imu$k.calib --export imu-tk-gyro=imu${k}_gyro.calib \
        --export imucal=imu${k}_imucal.json --export c-header=imu$k.h \
        --export rust=imu$k.rs --export ardupilot=imu$k.parm --export px4=imu$k.params
    run imu$k-accel log "$data/mpu9150-mikoff/imu$k.log" --rate 100 --output imu$k-accel.json
done
run ferraris log "$data/imucal/example_ferraris_session.csv" --rate 102.4 --gyro-unit deg/s \
    --output ferraris.json --export imucal=ferraris_imucal.json \
    --export px4=ferraris.params
run ferraris-regions log "$data/imucal/example_ferraris_session.csv" --rate 102.4 \
    --gyro-unit deg/s --regions "$data/imucal/example_ferraris_session_list.json" \
    --output ferraris-regions.json
run annotated log "$data/imucal/annotated_session.csv" --rate 204.8 --gyro-unit counts \
    --output annotated.json
run static-six static "$ex/imucal_static.csv" --positions classic-six --method ferraris \
    --output static-six.json
run demo demo --output demo.json
# The file names the outputs carry (provenance) are the same in both runs.
sed -i "s#$data#DATA#g; s#$ex#EX#g" ./*.json ./*.svg 2>/dev/null || true
