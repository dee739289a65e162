#!/usr/bin/env bash
# The pretraining experiment of docs/PRETRAINING.md: pretrain the tiny VoxelHound
# on synthetic domain A (five scene types), fine-tune on a small set of the
# held-out domain B (forest, standing in for real data), and compare with
# training on B alone for the same number of steps. Every run is scored on B's
# val split (every frame). Usage: experiments/pretrain/run.sh [WORK_DIR] (default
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
"$kennel" eval --data "$work/data-b" --checkpoint "$work/run-a/final.bpk" --out "$work/eval-a-zero-shot" --frames all
# 3. fine-tune A -> B, and B alone, for the same steps, per learning rate and
#    training seed (the seed sets the initialisation of B alone and the order
#    of the samples)
for lr in ${LRS:-1e-2 1e-3}; do
  for seed in ${SEEDS:-0 1 2}; do
    tag=lr$lr-seed$seed
    cfg=$work/model-$tag.toml
    sed -e "s/^lr = .*/lr = $lr/" -e "s/^seed = .*/seed = $seed/" "$model" > "$cfg"
    # --init starts a run; a stopped or finished one goes on from its own state
    init=(--init "$work/run-a/final.bpk")
    [ -f "$work/run-a-to-b-$tag/state.json" ] && init=()
    "$kennel" train --data "$work/data-b" --model-config "$cfg" --out "$work/run-a-to-b-$tag" "${init[@]}" --steps "$fine_steps"
    "$kennel" train --data "$work/data-b" --model-config "$cfg" --out "$work/run-b-$tag" --steps "$fine_steps"
    "$kennel" eval --data "$work/data-b" --checkpoint "$work/run-a-to-b-$tag/final.bpk" --out "$work/eval-a-to-b-$tag" --frames all
    "$kennel" eval --data "$work/data-b" --checkpoint "$work/run-b-$tag/final.bpk" --out "$work/eval-b-$tag" --frames all
  done
done

python3 - "$work" <<'PY'
import glob, json, os, sys
w = sys.argv[1]
print("run,miou,miou_truth_classes,iou_geometry,val_miou_per_epoch")
for e in ["eval-a-zero-shot"] + sorted(os.path.basename(p) for p in glob.glob(os.path.join(w, "eval-*-lr*"))):
    m = json.load(open(os.path.join(w, e, "metrics.json")))
    run = os.path.join(w, "run-" + e[len("eval-"):], "metrics.jsonl")
    curve = []
    if os.path.exists(run):
        curve = [round(json.loads(l)["val"]["miou"], 4) for l in open(run) if json.loads(l).get("val")]
    print(f"{e},{m['miou']:.4f},{m['miou_truth_classes']:.4f},{m['iou_geometry']:.4f},{' '.join(map(str, curve))}")
PY
