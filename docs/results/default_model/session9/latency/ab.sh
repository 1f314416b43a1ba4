#!/bin/bash
# back-to-back latency A/B: new code (HEAD) vs the code before this session's speed work (754524e)
cd /work/main
OLD="model/inputs.py model/predictor.py evaluation data/hand_track.py"
run() { # name size
  ROS_DOMAIN_ID=$((40 + RANDOM % 50)) timeout 400 .venv/bin/python benchmarks/online_latency.py --episodes 2 --frames 300 --periods 1.0 --param frames_size:=$2 --out /work/scratch/ab/$1 > /work/scratch/ab/$1.log 2>&1
  python3 -c "import json;r=json.load(open('/work/scratch/ab/$1/summary.json'))['results'][0];print('$1', r['load_before'], round(r['latency_s']['p50'],3), round(r['latency_s']['p90'],3), r['latency_s']['n'], {k: round(v) for k, v in r['stages_ms'].items() if k in ('inputs','denoise','decode','motion','outputs','total')})" >> /work/scratch/ab/summary.txt
}
old() { git checkout 754524e -- $OLD; }
new() { git checkout HEAD -- $OLD; }
for i in 1 2; do
  new; run new144_$i 144x192
  old; run old144_$i 144x192
  new
done
run newmodel_1 model
new; git status --short >> /work/scratch/ab/summary.txt
echo done >> /work/scratch/ab/summary.txt
