#!/usr/bin/python3
"""Open-loop action error of a trained checkpoint on demonstrations, for every
variant including the two Table-4 ablations (training/notebook/training-recipes-1-19.md,
"Evaluation"). This is NOT a closed-loop success rate (lamem-eval gives that,
through the C++ engine, for all six variants): the model is driven along the
expert's own trajectory, its vaults built from its own outputs step by step
as at inference, and at every step the DDIM chunk (seeded, CFG as in the
config) is compared with the expert's chunk.

Metrics per task and overall: MSE of the normalised six continuous
dimensions over the 16-step chunk, the same for the first action only, and
gripper agreement (binarised at 0.5, as the un-normalisation does). The
chunk MSE is also split by whether the expert changed its plan at the step:
"plan change" steps are the tenth of each episode's steps t >= 1 whose
chunk differs most from the chunk of t-1 shifted by one step (what
repeating the last decision would give). A policy that copies its history
(the "copycat" failure, training/notebook/results-recipes-1-19.md "Seventh recipe") gets better on the
other steps and worse on these.

Usage: /usr/bin/python3 training/lab/eval_open_loop.py --checkpoint runs/full/checkpoint --data data/val \\
           [--episodes 20] [--out eval.json]
Record held-out demonstrations with a seed range the training data did not
use, e.g. lamem-record --out data/val --episodes 5 --seed 100000.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # training/
from lamem_train import runtime_env  # noqa: E402

if __name__ == "__main__":
    runtime_env.ensure()

import argparse  # noqa: E402
import json  # noqa: E402

import torch  # noqa: E402

from lamem_ref.config import _ns  # noqa: E402
from lamem_ref.safetensors_io import load_file  # noqa: E402
from lamem_ref.tokenizer import PromptTokenizer  # noqa: E402
from lamem_train import data, policy_step  # noqa: E402
from lamem_train.build_model import build  # noqa: E402
from lamem_train.grad_vault import GradVault  # noqa: E402
from lamem_train.sampling import sample_chunk  # noqa: E402
from lamem_train.variants import VARIANTS, WOVEN  # noqa: E402


def load_checkpoint(d):
    """-> (model, cfg, mode, stats, tokenizer path) from an exported directory."""
    p = os.path.join(d, "config.json")
    with open(p) as f:
        raw = json.load(f)
    consumer = raw["memory"].get("consumer", "weaver")  # as the C++ loader reads it (common/model/config.h)
    mode = None if consumer in WOVEN else consumer
    variant = raw.get("training_variant", "full" if mode is None else mode)
    if variant == "policy":  # train_policy.py's per-frame policy: the full model, its memory as the config says
        variant = "full"
    if variant not in VARIANTS:
        raise ValueError(f"{p}: unknown training_variant {variant!r}")
    if VARIANTS[variant][2] != mode:
        raise ValueError(f"{p}: training_variant {variant} does not match memory.consumer {consumer}")
    cfg = _ns(raw)
    cfg.raw = raw
    model = build(cfg, mode, 0)
    sd = load_file(os.path.join(d, "model.safetensors"))
    missing, unexpected = model.load_state_dict(sd, strict=False)
    if missing or unexpected:
        raise ValueError(f"{d}: weights do not match variant {variant}: missing {missing[:4]}, "
                         f"unexpected {unexpected[:4]}")
    model.eval()
    return model, cfg, mode, variant, data.load_statistics(os.path.join(d, "dataset_statistics.json")), \
        os.path.join(d, "tokenizer.model")


def load_inputs(checkpoint, data_path, n_episodes, tool):
    """-> (model, cfg, mode, variant, Normalizer, tokenizer, episodes) for an
    evaluation tool; exits with a one-line error naming `tool` on bad input."""
    try:
        model, cfg, mode, variant, stats, tok_path = load_checkpoint(checkpoint)
        episodes = data.load_episodes(data_path, cfg.image_size)
        tok = PromptTokenizer(tok_path, cfg.llm.max_instruction_tokens)
    except (OSError, ValueError, KeyError, RuntimeError) as e:
        sys.exit(f"{tool}: {type(e).__name__}: {e}")
    if n_episodes:
        episodes = episodes[:n_episodes]
    return model, cfg, mode, variant, data.Normalizer(stats), tok, episodes


@torch.no_grad()
def evaluate(model, cfg, mode, episodes, norm, tok, seed=1):
    per_task = {}
    for ei, ep in enumerate(episodes):
        ids = tok.encode(ep.instruction)
        short, long_ = GradVault(cfg.memory.capacity), GradVault(cfg.memory.capacity)
        target = norm(ep.chunks)
        acc = per_task.setdefault(ep.task, dict(steps=0, chunk_mse=0.0, first_mse=0.0, gripper_agree=0.0,
                                                change_steps=0, change_mse=0.0))
        change = plan_changes(target)
        for t in range(len(ep)):
            z, extra = policy_step.step(model, cfg, mode, short, long_, t, ep.images[t], ids)
            x = sample_chunk(model.action_expert, z, extra, seed * 1000003 + ei * 1009 + t,
                             cfg.action_expert.cfg_scale).clamp(-1, 1)
            err = (x[:, :6] - target[t][:, :6]) ** 2
            acc["steps"] += 1
            acc["chunk_mse"] += float(err.mean())
            acc["first_mse"] += float(err[0].mean())
            acc["gripper_agree"] += float(((x[:, 6] >= 0.5) == (target[t][:, 6] >= 0.5)).float().mean())
            if change[t]:
                acc["change_steps"] += 1
                acc["change_mse"] += float(err.mean())
    total = dict(steps=0, chunk_mse=0.0, first_mse=0.0, gripper_agree=0.0, change_steps=0, change_mse=0.0)
    for a in per_task.values():
        for k in total:
            total[k] += a[k]
    out = {}
    for name, a in list(per_task.items()) + [("all", total)]:
        n = max(1, a["steps"])
        nc, ns = max(1, a["change_steps"]), max(1, a["steps"] - a["change_steps"])
        out[name] = dict(steps=a["steps"], chunk_mse=a["chunk_mse"] / n, first_mse=a["first_mse"] / n,
                         gripper_agree=a["gripper_agree"] / n, change_steps=a["change_steps"],
                         change_mse=a["change_mse"] / nc, steady_mse=(a["chunk_mse"] - a["change_mse"]) / ns)
    return out


def plan_changes(target, fraction=0.1):
    """[T] bool: the steps t >= 1 whose expert chunk differs most from the
    chunk of t-1 shifted by one step (the top `fraction` of the episode)."""
    T = len(target)
    flags = torch.zeros(T, dtype=torch.bool)
    if T < 2:
        return flags
    d = ((target[1:, :-1, :6] - target[:-1, 1:, :6]) ** 2).mean(dim=(1, 2))  # [T-1]: step t = index + 1
    k = max(1, int(round(fraction * len(d))))
    flags[1 + torch.topk(d, k).indices] = True
    return flags


def tool_arguments():
    """The arguments every evaluation tool over demonstrations takes (this
    one, memory_probe.py, answer_probe.py); each adds its own."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoint", required=True, help="an exported checkpoint directory")
    ap.add_argument("--data", required=True, help="demonstration file or directory (docs/DATA.md)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default="", help="also write the results as JSON here")
    return ap


def main():
    ap = tool_arguments()
    ap.add_argument("--episodes", type=int, default=0, help="first N episodes only (0: all)")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    model, cfg, mode, variant, norm, tok, episodes = load_inputs(args.checkpoint, args.data, args.episodes,
                                                                 "eval_open_loop.py")
    res = evaluate(model, cfg, mode, episodes, norm, tok, args.seed)
    print(f"{variant} ({args.checkpoint}) on {args.data}: {len(episodes)} episodes")
    print(f"{'task':<12} {'steps':>6} {'chunk MSE':>10} {'a_t MSE':>10} {'gripper':>8} {'plan change':>12} "
          f"{'other steps':>12}")
    for name, r in res.items():
        print(f"{name:<12} {r['steps']:>6} {r['chunk_mse']:>10.4f} {r['first_mse']:>10.4f} {r['gripper_agree']:>8.3f} "
              f"{r['change_mse']:>12.4f} {r['steady_mse']:>12.4f}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(dict(variant=variant, checkpoint=args.checkpoint, data=args.data, results=res), f, indent=2)


if __name__ == "__main__":
    main()
