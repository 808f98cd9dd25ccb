#!/usr/bin/env bash
# MuJoCo Warp against MJX's JAX implementation on one GPU (docs/performance.md), in one 10-minute call:
#   bash scripts/gpu_warp.sh
# Needs MuJoCo's wheels (and pytest's) in .whl/ and warp-lang 1.18.0 unpacked from .warp/warp.tar.xz.part*
# (the wheel's warp/ tree, xz-compressed and split so that each part fits one call's carry; parts carried by
# earlier calls to the same warm machine wait in /tmp/wp).  Writes $OUT/warp-*.json and the logs, and
# $OUT/warp_agreement.tgz (the paired sweep of sweeps/warp_agreement.yaml).
set -uo pipefail
source scripts/gpu_env.sh
mkdir -p /tmp/wp
cp .warp/warp.tar.xz.part* /tmp/wp/ 2>/dev/null || true
if ! PYTHONPATH=/tmp/site python3 -c "import warp" 2>/dev/null; then
  cat /tmp/wp/warp.tar.xz.part* | xz -d | tar -x -C /tmp/site || { echo "warp-lang parts incomplete: $(ls /tmp/wp)"; exit 1; }
fi
# agreement: the randomized closed loop under both implementations, and the option's errors
python3 -m pytest -q -p no:cacheprovider tests/test_physics_backend.py 2>&1 | tail -5 | tee "$OUT/warp-test.log"
# the same 1,024 scenarios of the default mix under both (sweeps/warp_agreement.yaml): the paired table
w=$(mktemp -d)
python3 -m hicjax.cli sweep sweeps/warp_agreement.yaml --out "$w/warp_agreement" --json > "$w/agree.json" 2> "$w/agree.log"
rm -rf "$w/warp_agreement/chunks"; mv "$w/agree.log" "$w/warp_agreement/sweep.log"
tar -czf "$OUT/warp_agreement.tgz" -C "$w" warp_agreement
b="--batch 8192 32768 131072 --steps 3000 --repeat 1 --kind bare sweep"
python3 -m hicjax.bench $b --physics jax warp --json "$OUT/warp-auto.json" 2>&1 | grep -v "^Module" | tail -20 | tee "$OUT/warp-auto.log"
for g in warp_staged none; do
  python3 -m hicjax.bench $b --physics warp "run.warp_graph=$g" --json "$OUT/warp-$g.json" 2>&1 | grep -v "^Module" \
    | tail -12 | tee "$OUT/warp-$g.log"
done
