#!/usr/bin/env bash
# The pretraining experiment of docs/PRETRAINING.md: pretrain the tiny VoxelHound
# on synthetic domain A (five scene types), fine-tune on a small set of the
# held-out domain B (forest, standing in for real data), and compare with
# training on B alone for the same number of steps. Every run is scored on B's
# val split. Usage: experiments/pretrain/run.sh [WORK_DIR] (default
# target/pretrain); KENNEL=path/to/kennel picks the binary.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
work=${1:-$root/target/pretrain}
kennel=${KENNEL:-$root/target/release/kennel}
model=$root/configs/model-tiny.toml
pre_steps=${PRE_STEPS:-600}
fine_steps=${FINE_STEPS:-200}
mkdir -p "$work"

"$kennel" generate --config "$here/domain-a.toml" --out "$work/data-a" --resume
"$kennel" generate --config "$here/domain-b.toml" --out "$work/data-b" --resume

# 1. pretrain on A
"$kennel" train --data "$work/data-a" --model-config "$model" --out "$work/run-a" --steps "$pre_steps"
# 2. A zero-shot on B
"$kennel" eval --data "$work/data-b" --checkpoint "$work/run-a/final.bpk" --out "$work/eval-a-zero-shot"
# 3. fine-tune A -> B, and B alone, for the same steps, at the model config's
#    learning rate (1e-2) and at a tenth of it
for lr in 1e-2 1e-3; do
  cfg=$model
  [ "$lr" = 1e-3 ] && cfg=$here/model-tiny-lr1e-3.toml
  "$kennel" train --data "$work/data-b" --model-config "$cfg" --out "$work/run-a-to-b-lr$lr" --init "$work/run-a/final.bpk" --steps "$fine_steps"
  "$kennel" train --data "$work/data-b" --model-config "$cfg" --out "$work/run-b-lr$lr" --steps "$fine_steps"
  "$kennel" eval --data "$work/data-b" --checkpoint "$work/run-a-to-b-lr$lr/final.bpk" --out "$work/eval-a-to-b-lr$lr"
  "$kennel" eval --data "$work/data-b" --checkpoint "$work/run-b-lr$lr/final.bpk" --out "$work/eval-b-lr$lr"
done

python3 - "$work" <<'PY'
import json, sys, os
w = sys.argv[1]
print("run,miou,iou_geometry")
for name in ["eval-a-zero-shot"] + [f"eval-{r}-lr{lr}" for lr in ["1e-2", "1e-3"] for r in ["a-to-b", "b"]]:
    m = json.load(open(os.path.join(w, name, "metrics.json")))
    print(f"{name},{m['miou']:.4f},{m['iou_geometry']:.4f}")
for run in [f"run-{r}-lr{lr}" for lr in ["1e-2", "1e-3"] for r in ["a-to-b", "b"]]:
    print(run, "val mIoU per epoch:",
          [round(json.loads(l)["val"]["miou"], 4) for l in open(os.path.join(w, run, "metrics.jsonl")) if json.loads(l).get("val")])
PY
