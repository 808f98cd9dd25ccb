#!/usr/bin/env bash
# End to end against the bench on one GPU (docs/performance.md), in one 10-minute call:
#   bash scripts/gpu_e2e.sh [BATCHES]      # default "10240 32768"
# For each batch N: `hicjax sweep` of the default mix (12 s rollouts, one chunk of N, seed 20261221) and the bench's
# closed loop at N in the same process family; writes $OUT/e2e-N.json (the sweep's summary: wall time, items),
# $OUT/e2e-N.log (its per-chunk lines: simulation with metrics, writing), $OUT/e2e-bench.json and $OUT/e2e.md (the
# sweep's env-steps/s over its wall time and over its chunk's time, against the bench's closed loop).
set -uo pipefail
source scripts/gpu_env.sh
batches=${1:-"10240 32768"}
work=$(mktemp -d)
printf 'base: configs/default.yaml\nvariants: {default: {}}\nseed: 20261221\n' > "$work/default.yaml"
for n in $batches; do
  timeout 240 python3 -m hicjax.cli sweep "$work/default.yaml" --rollouts "$n" --chunk "$n" --out "$work/e2e-$n" \
    --json > "$OUT/e2e-$n.json" 2> "$OUT/e2e-$n.log"
  tail -5 "$OUT/e2e-$n.log"
done
timeout 200 python3 -m hicjax.bench --batch $batches --kind closed --json "$OUT/e2e-bench.json" 2>&1 | grep -v "^Module" | tail -8
python3 - "$OUT" $batches <<'PY' | tee "$OUT/e2e.md"
import json, re, sys
out, batches = sys.argv[1], [int(b) for b in sys.argv[2:]]
bench = {r["batch"]: r for r in json.load(open(f"{out}/e2e-bench.json")) if r["kind"] == "closed"}
print("| batch | sweep env-steps/s (wall) | its chunk: simulation and metrics, compile included | bench closed loop | ratio (wall) | ratio (chunk) |")
print("|---|---|---|---|---|---|")
for n in batches:
    s = json.load(open(f"{out}/e2e-{n}.json"))
    steps = 12000 * s["items"]
    sim = [float(x) for x in re.findall(r"simulated with their metrics ([\d.]+) s", open(f"{out}/e2e-{n}.log").read())]
    b = bench[n]["env_steps_per_s"]
    wall = steps / s["wall_time_s"]
    simr = steps / sum(sim) if sim else float("nan")
    print(f"| {n:,} | {wall / 1e6:.2f} M | {simr / 1e6:.2f} M | {b / 1e6:.2f} M | {wall / b:.2f} | {simr / b:.2f} |")
PY
