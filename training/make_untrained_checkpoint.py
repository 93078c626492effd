#!/usr/bin/python3
"""Writes a seeded-init (UNTRAINED) checkpoint directory for a config:
config.json (name/note say untrained), model.safetensors (state_dict keys of
lamem_ref.model.LaMemVLA incl. the memory modules), tokenizer.model and a
placeholder dataset_statistics.json.

Usage: /usr/bin/python3 training/make_untrained_checkpoint.py [--config configs/tiny.json]
           [--out checkpoints/tiny-untrained] [--dtype F16] [--seed 0]
"""

import argparse
import json
import os
import shutil
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lamem_ref.config import load_config  # noqa: E402
from lamem_ref.model import LaMemVLA, randomize_  # noqa: E402
from lamem_ref.safetensors_io import save_file  # noqa: E402

# Bridge-like placeholder statistics (q01/q99 of each action dimension).
STATS = {"untrained": {"action": {
    "q01": [-0.029, -0.041, -0.026, -0.080, -0.093, -0.208, 0.0],
    "q99": [0.029, 0.041, 0.041, 0.080, 0.079, 0.200, 1.0],
    "mask": [True, True, True, True, True, True, False]}}}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="configs/tiny.json")
    ap.add_argument("--out", default="checkpoints/tiny-untrained")
    ap.add_argument("--dtype", default="F16", choices=["F32", "F16", "BF16"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tokenizer", default="checkpoints/tiny-untrained/tokenizer.model")
    args = ap.parse_args()
    cfg = load_config(args.config)
    raw = dict(cfg.raw)
    raw["name"] = raw["name"] + "-untrained"
    raw["note"] = f"UNTRAINED: seeded random init (seed {args.seed}); actions are meaningless. " + raw.get("note", "")
    model = LaMemVLA(cfg, with_memory=True)
    randomize_(model, args.seed)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "config.json"), "w") as f:
        json.dump(raw, f, indent=2)
    save_file(model.state_dict(), os.path.join(args.out, "model.safetensors"), dtype=args.dtype,
              metadata={"name": raw["name"], "untrained": "true"})
    tok_out = os.path.join(args.out, "tokenizer.model")
    if os.path.abspath(args.tokenizer) != os.path.abspath(tok_out):
        shutil.copy(args.tokenizer, tok_out)
    with open(os.path.join(args.out, "dataset_statistics.json"), "w") as f:
        json.dump(STATS, f, indent=2)
    n = sum(p.numel() for p in model.parameters())
    print(f"wrote {args.out}: {n} parameters as {args.dtype}")


if __name__ == "__main__":
    main()
