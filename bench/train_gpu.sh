#!/usr/bin/env bash
# Train the DRL policy on a GPU machine for ~10 minutes (or MINUTES), then export the model.
# Usage:
#   bench/train_gpu.sh                 # from the repository root; writes runs/gpu/ and models/coroute_drl_gpu.pt
#   MINUTES=8 RESUME_FROM=models/coroute_drl.pt bench/train_gpu.sh
# Needs: python with torch (CUDA build), numpy, tqdm, matplotlib; no network, no ROS.
# With several GPUs: NPROC=4 bench/train_gpu.sh (DistributedDataParallel, NCCL).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-$( [ -x .venv/bin/python ] && echo .venv/bin/python || echo python3 )}
MINUTES=${MINUTES:-10}
OUT=${OUT:-runs/gpu}
NPROC=${NPROC:-1}
LR=${LR:-1e-4}
VEHICLES=${VEHICLES:-random}  # random vehicle sets per instance (the shipped model is vehicle-aware); or paper
mkdir -p "$OUT"
"$PY" - <<'PY'
import torch
print("torch", torch.__version__, "cuda", torch.cuda.is_available(),
      torch.cuda.get_device_name(0) if torch.cuda.is_available() else "-")
PY
ARGS=(train --out "$OUT" --minutes "$MINUTES" --device auto --lr "$LR" --samples 16
      --batch-nodes 81920 --epoch-steps 25 --warmup-steps 50 --ckpt-minutes 2 --threads 4 --resume
      --vehicles "$VEHICLES" --paper-share 0.3 --new-lr-scale "${NEW_LR_SCALE:-10}")
if [ -n "${RESUME_FROM:-}" ]; then
  ARGS+=(--init "$RESUME_FROM")  # warm start (used only when $OUT has no last.pt yet)
fi
if [ "$NPROC" -gt 1 ]; then
  "$PY" -m torch.distributed.run --nproc_per_node "$NPROC" --master_addr 127.0.0.1 -m coroute_ros "${ARGS[@]}" \
    2>&1 | tee "$OUT/train.log"
else
  "$PY" -m coroute_ros "${ARGS[@]}" 2>&1 | tee "$OUT/train.log"
fi
"$PY" -m coroute_ros train --export "$OUT/best.pt" --to "${MODEL_OUT:-models/coroute_drl_gpu.pt}"
echo "curve: $OUT/curve.csv $OUT/curve.png"
