#!/bin/bash
# Scores simulated sessions of sensors unlike the MPU-9150 (README, section 4b):
#   scripts/score_unlike.sh NAME "SIM ARGS"   (five seeds; needs python3 with numpy)
# e.g. scripts/score_unlike.sh ahrs "--noise 1e-4 --tremor 1e-3 --offset 5e-4 --hold 5 --poses 16"
#      scripts/score_unlike.sh fxos "--noise 1e-3 --quant 2.44e-4 --poses 14 --offset 3e-4 --unit ms2"
# Per seed: the model chosen, the 5-fold held-out norm error (auto, plain full, plain
# scale, mg), z (held-out error over stated error), and the true norm error over the
# sphere against the stated one.
set -e
name=$1; simargs=$2
here=$(cd "$(dirname "$0")" && pwd)
cal="$here/../target/release/examples/calibrate"
[ -x "$cal" ] || cargo build --release -p accel-cal --example calibrate
out=${OUT:-target/unlike}; mkdir -p "$out"
for s in ${SEEDS:-1 2 3 4 5}; do
  f="$out/$name.$s"
  python3 "$here/sim_unlike.py" "$f.csv" --seed "$s" $simargs
  "$cal" --log "$f.csv" --rate 100 --cross-validate --output "$f.json" > "$f.txt" 2>&1 || { echo "$name seed $s failed: $(tail -1 "$f.txt")"; continue; }
  python3 - "$f.json" "$f.csv.truth.json" <<'PY'
import json, sys, numpy as np
r = json.load(open(sys.argv[1])); tr = json.load(open(sys.argv[2])); cv = r['cross_validation']
q = r['quality']; mc = q.get('model_choice') or {}
b = np.array(tr['b']); K = np.array(tr['K']); be = np.array(r['bias']); Ke = np.array(r['matrix'])
v = np.random.default_rng(0).normal(size=(2000, 3)); v /= np.linalg.norm(v, axis=1)[:, None]
f = ((b + v @ K.T) - be) @ np.linalg.inv(Ke).T; e = (np.linalg.norm(f, axis=1) - 1) * 1e3
full = (cv.get('full') or {}).get('rms_mg', float('nan'))
print("%s: %d poses, %s prior %s | held out: auto %.3f, full %.3f, scale %.3f mg, z %.2f | sphere: true %.3f, stated %.3f mg"
      % (sys.argv[1], q['poses'], mc.get('chosen'), mc.get('chosen_prior_sd'), cv['chosen']['rms_mg'],
         full, cv['scale']['rms_mg'], cv['chosen']['z_rms'] or float('nan'),
         np.sqrt((e ** 2).mean()), q['predicted_norm_error']['rms_mg']))
PY
done
