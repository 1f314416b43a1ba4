#!/bin/bash
cd /work/main
run() { # name size
  ROS_DOMAIN_ID=$((40 + RANDOM % 50)) timeout 500 .venv/bin/python benchmarks/online_latency.py --episodes 4 --frames 300 --periods 1.0 --param frames_size:=$2 --out /work/scratch/ab/$1 > /work/scratch/ab/$1.log 2>&1
  python3 -c "import json;r=json.load(open('/work/scratch/ab/$1/summary.json'))['results'][0];print('$1', r['load_before'], round(r['latency_s']['p50'],3), round(r['latency_s']['p90'],3), r['latency_s']['n'], r['windows_dropped'], {k: round(v) for k, v in r['stages_ms'].items() if k in ('inputs','denoise','decode','motion','outputs','total')})" >> /work/scratch/ab/summary2.txt
}
for i in 1 2; do run n144_40_$i 144x192; run nmodel_40_$i model; done
echo done >> /work/scratch/ab/summary2.txt
