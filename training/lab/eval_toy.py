#!/usr/bin/python3
"""Evaluates a checkpoint from train_tiny.py on fresh toy-reach episodes with
the reference model (which the C++ engine matches to 1e-4): per step, the
memory read (seeker + condensers over the vaults), the weaver, a DDIM-10
sample with CFG, un-normalisation; then the memory write.

Reports: direction accuracy (sign of the first predicted action's dims 0/1
equals the instruction's direction) and gripper accuracy over the chunk.

Usage: /usr/bin/python3 training/lab/eval_toy.py CHECKPOINT_DIR [--episodes 20]
"""

import argparse
import json
import os
import random
import sys

import torch

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # training/
import train_tiny as toy  # noqa: E402
from lamem_ref import memory as mem  # noqa: E402
from lamem_ref.action_expert import ddim_sample, unnormalize  # noqa: E402
from lamem_ref.config import load_config  # noqa: E402
from lamem_ref.model import LaMemVLA  # noqa: E402
from lamem_ref.safetensors_io import load_file  # noqa: E402
from lamem_ref.tokenizer import PromptTokenizer  # noqa: E402
from lamem_ref.vision import encode_image  # noqa: E402


@torch.no_grad()
def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("checkpoint")
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1000)
    args = ap.parse_args()
    torch.set_num_threads(1)
    cfg = load_config(os.path.join(args.checkpoint, "config.json"))
    model = LaMemVLA(cfg, with_memory=True)
    model.load_state_dict(load_file(os.path.join(args.checkpoint, "model.safetensors")))
    tok = PromptTokenizer(os.path.join(args.checkpoint, "tokenizer.model"), cfg.llm.max_instruction_tokens)
    with open(os.path.join(args.checkpoint, "dataset_statistics.json")) as f:
        stats = next(iter(json.load(f).values()))["action"]
    rng = random.Random(args.seed)
    dir_ok = dir_n = grip_ok = grip_n = 0
    for ep in range(args.episodes):
        color, dname = rng.choice(list(toy.COLORS)), rng.choice(list(toy.DIRS))
        d = toy.DIRS[dname]
        pos = [rng.uniform(0.3, 0.7), rng.uniform(0.3, 0.7)]
        ids = tok.encode(f"move the {color} block {dname}")
        memory = mem.MemoryModule(model_memory_weights(model))
        for t in range(toy.EPISODE):
            img = toy.render(cfg.image_size, toy.COLORS[color], pos)
            x_t = encode_image(model.vision, model.projector, img)
            instr = model.llm.embed_tokens(torch.tensor(ids))
            m_s, m_l, _ = memory.read(t, x_t, instr)
            z = model.weaver(model.llm, ids, x_t, m_s if cfg.memory.use_short else None,
                             m_l if cfg.memory.use_long else None)
            x = ddim_sample(model.action_expert, z, seed=ep * 100 + t, cfg_scale=cfg.action_expert.cfg_scale)
            a = unnormalize(x, stats["q01"], stats["q99"], stats["mask"])
            axis = 0 if d[0] else 1
            dir_ok += int((a[0, axis] > 0) == (d[axis] > 0))
            dir_n += 1
            want = torch.tensor([1.0 if t + k < toy.EPISODE // 2 else 0.0 for k in range(toy.HORIZON)])
            grip_ok += int((a[:, 6] == want).sum())
            grip_n += toy.HORIZON
            memory.write(t, x_t, z)
            pos = [min(max(pos[0] + toy.STEP * d[0], 0.0), 1.0), min(max(pos[1] + toy.STEP * d[1], 0.0), 1.0)]
    print(f"{args.checkpoint}: direction accuracy {dir_ok / dir_n:.3f} ({dir_n} steps), "
          f"gripper accuracy {grip_ok / grip_n:.3f}")


def model_memory_weights(model):
    """A MemoryWeights view over the model's curator/seeker/condenser modules."""
    w = mem.MemoryWeights.__new__(mem.MemoryWeights)
    torch.nn.Module.__init__(w)
    m = model.cfg.memory
    w.cfg = mem.MemoryConfig(hidden=model.cfg.llm.hidden, n_short_tokens=m.n_short_tokens, capacity=m.capacity,
                             top_k=m.top_k, n_query_slots=m.n_query_slots, n_short_latents=m.n_short_latents,
                             n_long_latents=m.n_long_latents, heads=m.heads, mlp_ratio=m.mlp_ratio,
                             blocks=m.blocks, use_short=m.use_short, use_long=m.use_long)
    for name in ("curator", "seeker", "condenser"):
        if hasattr(model, name):
            setattr(w, name, getattr(model, name))
    return w


if __name__ == "__main__":
    toy.reexec_with_fast_env()
    main()
