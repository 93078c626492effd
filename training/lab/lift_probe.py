#!/usr/bin/python3
"""What does the policy ask for once it holds the cup? (hidden's lift, open loop)

On held-out hidden demonstrations the checkpoint is driven along the
expert's path, its vaults built from its own outputs (policy_step.py). At
the steps where the expert holds the goal cup (the grasp and the lift: the
episode ends at the 5 cm lift), it samples the action chunk (seeded DDIM,
the config's CFG) and prints the fingertip height the chunk's rows ask for
against the expert's, and how many rows ask to open the gripper. A policy
that lowers the cup it has grasped shows target heights below the tip's.

Usage: /usr/bin/python3 training/lab/lift_probe.py --checkpoint runs/m38_dag3/checkpoint --data data/r6/val50
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # training/
from lamem_train import runtime_env  # noqa: E402

if __name__ == "__main__":
    runtime_env.ensure()

import argparse  # noqa: E402

import torch  # noqa: E402

from decision_probe import unnormalize  # noqa: E402
from eval_open_loop import load_checkpoint  # noqa: E402
from lamem_ref.config import action_representation, state_dim  # noqa: E402
from lamem_ref.tokenizer import PromptTokenizer  # noqa: E402
from lamem_train import action_space, data, policy_step  # noqa: E402
from lamem_train.grad_vault import GradVault  # noqa: E402
from lamem_train.sampling import sample_chunk  # noqa: E402

CUP = 3


@torch.no_grad()
def probe(model, cfg, mode, stats, episodes, tok, seed=7):
    if action_representation(cfg) != "absolute":
        raise ValueError("the probe reads absolute targets")
    snorm = action_space.StateNormalizer(stats) if state_dim(cfg) else None
    rows = []
    for ei, ep in enumerate(episodes):
        if ep.task != "hidden":
            continue
        held = ((ep.objects[:, :, 8] > 0.5) & (ep.objects[:, :, 0] == CUP)).any(-1)
        steps = set(held.nonzero()[:, 0].tolist())
        if not steps:
            continue
        ids = tok.encode(ep.instruction)
        q = action_space.observation_states(ep)
        expert = action_space.convert_chunks(ep.chunks, q[:, :3], "absolute")
        states = snorm(q) if snorm else None
        short, long_ = GradVault(cfg.memory.capacity), GradVault(cfg.memory.capacity)
        for t in range(len(ep)):
            s = states[t] if states is not None else None
            z, extra = policy_step.step(model, cfg, mode, short, long_, t, ep.images[t], ids, {}, s)
            if t not in steps:
                continue
            a = unnormalize(sample_chunk(model.action_expert, z, extra, seed * 1000003 + ei * 1009 + t,
                                         cfg.action_expert.cfg_scale).clamp(-1, 1), stats)
            rows.append(dict(seed=ep.seed, t=t, tip=float(q[t, 2]), model=a[:4, 2].tolist(),
                             expert=expert[t, :4, 2].tolist(), opens=int((a[:4, 6] > 0.5).sum())))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--episodes", type=int, default=20)
    args = ap.parse_args()
    torch.set_num_threads(1)
    try:
        model, cfg, mode, variant, stats, tok_path = load_checkpoint(args.checkpoint)
        episodes = [e for e in data.load_episodes(args.data, cfg.image_size) if e.task == "hidden"][:args.episodes]
        rows = probe(model, cfg, mode, stats, episodes, PromptTokenizer(tok_path, cfg.llm.max_instruction_tokens))
    except (OSError, ValueError, KeyError, RuntimeError) as e:
        sys.exit(f"lift_probe.py: {type(e).__name__}: {e}")
    low = {}
    for r in rows:
        low[r["seed"]] = min(low.get(r["seed"], 1.0), r["tip"])
    for r in rows:
        print(f"seed {r['seed']} t {r['t']}: tip z {r['tip']:.3f}; model rows 0-3 z "
              + " ".join(f"{v:.3f}" for v in r["model"]) + "; expert " + " ".join(f"{v:.3f}" for v in r["expert"])
              + f"; rows asking to open {r['opens']}/4")
    for name, part in (("grasp", [r for r in rows if r["tip"] <= low[r["seed"]] + 0.01]),
                       ("lifted", [r for r in rows if r["tip"] > low[r["seed"]] + 0.01])):
        up = sum(r["model"][0] > r["tip"] + 0.005 for r in part)
        down = sum(r["model"][0] < r["tip"] - 0.005 for r in part)
        print(f"lift_probe.py: {len(part)} {name} steps: first row above the tip {up}, below {down}, "
              f"asking to open {sum(r['opens'] > 0 for r in part)}")


if __name__ == "__main__":
    main()
