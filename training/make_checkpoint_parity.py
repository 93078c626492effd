#!/usr/bin/python3
"""Trained-checkpoint parity fixture: the PyTorch reference's action chunks
for the first --frames steps of one recorded episode, for the C++ engine to
reproduce (tests/checkpoint_parity_test.cc, tolerance 1e-3 on F16 weights).

  /usr/bin/python3 training/make_checkpoint_parity.py --checkpoint checkpoints/tiny-tabletop \\
      --data data/recipe_tiny/val --task pick_place --frames 24 --out tests/fixtures/checkpoint_parity

Writes <out>/frame_<t>.png (the recorded image, lossless) and <out>/expected.json:
{checkpoint, model_id, task, seed, instruction, frames: [{step, seed, state, chunk [H][7]}]}.
Each step in order, as the pipeline runs it: X_t, the state token, the memory
read (seeker, condensers) when the checkpoint uses memory, the weaver, DDIM
with the step's seed (CFG from the config), un-normalisation, then the
memory write. The seed of step t is 1000 + t (any fixed seed would do: the
test sends it in Observation.seed).
"""

import argparse
import json
import os
import sys

import numpy as np
import torch
from PIL import Image

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lamem_ref.action_expert import ddim_sample, unnormalize  # noqa: E402
from lamem_ref.config import load_config, state_dim  # noqa: E402
from lamem_ref.model import LaMemVLA  # noqa: E402
from lamem_ref.safetensors_io import load_file  # noqa: E402
from lamem_ref.tokenizer import PromptTokenizer  # noqa: E402
from lamem_train import action_space, data, policy_step  # noqa: E402
from lamem_train.grad_vault import GradVault  # noqa: E402


@torch.no_grad()
def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--data", required=True, help="recorded demonstrations (docs/DATA.md)")
    ap.add_argument("--task", default="pick_place")
    ap.add_argument("--frames", type=int, default=24)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    torch.set_num_threads(2)
    cfg = load_config(os.path.join(args.checkpoint, "config.json"))
    model = LaMemVLA(cfg, with_memory=cfg.memory.use_short or cfg.memory.use_long)
    weights = load_file(os.path.join(args.checkpoint, "model.safetensors"))
    missing, unexpected = model.load_state_dict(weights, strict=False)
    needed = [k for k in missing if not (k.startswith(("curator.", "seeker.", "condenser."))
                                         and not (cfg.memory.use_short or cfg.memory.use_long))]
    if needed or unexpected:
        sys.exit(f"make_checkpoint_parity.py: weights do not match the config: missing {needed[:5]}, "
                 f"unexpected {unexpected[:5]}")
    model.eval()
    with open(os.path.join(args.checkpoint, "dataset_statistics.json")) as f:
        stats = json.load(f)
    a = next(iter(stats.values()))["action"]
    snorm = action_space.StateNormalizer(stats) if state_dim(cfg) else None
    tok = PromptTokenizer(os.path.join(args.checkpoint, "tokenizer.model"), cfg.llm.max_instruction_tokens)
    ep = next((e for e in data.load_episodes(args.data, cfg.image_size)
               if e.task == args.task and len(e) >= args.frames), None)
    if ep is None:
        sys.exit(f"make_checkpoint_parity.py: no {args.task} episode of >= {args.frames} steps in {args.data}")
    qs = action_space.observation_states(ep)
    ids = tok.encode(ep.instruction)
    short, long_ = GradVault(cfg.memory.capacity), GradVault(cfg.memory.capacity)
    os.makedirs(args.out, exist_ok=True)
    frames = []
    for t in range(args.frames):
        q = snorm(qs[t]) if snorm else None
        z, _ = policy_step.step(model, cfg, None, short, long_, t, ep.images[t], ids, state=q)
        x = ddim_sample(model.action_expert, z, 1000 + t, cfg.action_expert.cfg_scale)
        chunk = unnormalize(x, a["q01"], a["q99"], a["mask"])
        Image.fromarray(ep.images[t].numpy()).save(os.path.join(args.out, f"frame_{t:02d}.png"))
        frames.append(dict(step=t, seed=1000 + t, state=[float(v) for v in qs[t]],
                           chunk=[[float(v) for v in row] for row in chunk]))
    out = dict(checkpoint=os.path.normpath(args.checkpoint), model_id=cfg.raw["name"], task=ep.task,
               seed=ep.seed, instruction=ep.instruction, frames=frames)
    with open(os.path.join(args.out, "expected.json"), "w") as f:
        json.dump(out, f, indent=1)
    print(f"make_checkpoint_parity.py: {args.frames} frames of {ep.task}/{ep.seed} -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
