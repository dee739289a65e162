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
# 3. fine-tune A -> B, and B alone, for the same steps
"$kennel" train --data "$work/data-b" --model-config "$model" --out "$work/run-a-to-b" --init "$work/run-a/final.bpk" --steps "$fine_steps"
"$kennel" train --data "$work/data-b" --model-config "$model" --out "$work/run-b" --steps "$fine_steps"
"$kennel" eval --data "$work/data-b" --checkpoint "$work/run-a-to-b/final.bpk" --out "$work/eval-a-to-b"
"$kennel" eval --data "$work/data-b" --checkpoint "$work/run-b/final.bpk" --out "$work/eval-b"

python3 - "$work" <<'PY'
import json, sys, os
w = sys.argv[1]
print("run,miou,iou_geometry")
for name in ["eval-a-zero-shot", "eval-a-to-b", "eval-b"]:
    m = json.load(open(os.path.join(w, name, "metrics.json")))
    print(f"{name},{m['miou']:.4f},{m['iou_geometry']:.4f}")
for run in ["run-a-to-b", "run-b"]:
    print(run, "val mIoU per epoch:",
          [round(json.loads(l)["val"]["miou"], 4) for l in open(os.path.join(w, run, "metrics.jsonl")) if json.loads(l).get("val")])
PY
