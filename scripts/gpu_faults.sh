#!/usr/bin/env bash
# sweeps/faults.yaml on one GPU (11 variants × 10,240 rollouts of 12 s), resumable across calls: each call resumes
# the sweep directory it is given back as runs/gpu-faults.tgz (carry it with .whl) and stops inside its limit, so
#   bash scripts/gpu_faults.sh        # as often as it takes; $OUT/faults.txt says "done" when every point is in
# writes $OUT/faults.tgz (the sweep directory: points.csv, paired.csv, the spec and its log) and, once done,
# $OUT/faults-rollouts.csv.xz.partNN (every rollout's metrics and scenario, xz, in parts: cat them).  FAULT_ROLLOUTS=N for another size.
set -uo pipefail
source scripts/gpu_env.sh
work=/tmp/hicjax-faults
mkdir -p "$work"
if [ ! -d "$work/faults" ] && [ -f runs/gpu-faults.tgz ]; then tar -xzf runs/gpu-faults.tgz -C "$work"; fi
timeout -s INT "${FAULT_LIMIT:-540}" python3 -m hicjax.cli sweep sweeps/faults.yaml --out "$work/faults" \
  --rollouts "${FAULT_ROLLOUTS:-10240}" --json > "$work/faults-summary.json" 2>> "$work/faults.log"
rc=$?
cp "$work/faults.log" "$work/faults/sweep.log" 2>/dev/null
[ $rc = 0 ] && mv "$work/faults-summary.json" "$work/faults/summary-cli.json"
if [ $rc = 0 ]; then  # done: the tables without the chunks; the per-rollout rows in xz, split in parts < 16 MiB
  rm -rf "$work/faults/chunks"
  if command -v xz > /dev/null; then xz -T0 -6 -f "$work/faults/rollouts.csv"; else python3 -c "import lzma, shutil, sys
with open(sys.argv[1], 'rb') as i, lzma.open(sys.argv[1] + '.xz', 'wb') as o: shutil.copyfileobj(i, o)" \
    "$work/faults/rollouts.csv" && rm "$work/faults/rollouts.csv"; fi
  split -b 15M -d "$work/faults/rollouts.csv.xz" "$OUT/faults-rollouts.csv.xz.part"
  tar -czf "$OUT/faults.tgz" -C "$work" --exclude rollouts.csv.xz faults
else  # to resume: the chunks too (comes back when small enough; on the same warm machine $work stays anyway)
  tar -czf "$OUT/faults.tgz" -C "$work" faults
fi
echo "faults: $([ $rc = 0 ] && echo done || echo "to resume (rc $rc)")" | tee "$OUT/faults.txt"
grep -v Warning "$work/faults.log" | tail -5
