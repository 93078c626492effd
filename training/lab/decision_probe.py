#!/usr/bin/python3
"""Does the policy act on its memory where only the memory knows the answer?

Open loop, on held-out demonstrations of cue and hidden (the two tasks whose
answer is shown only during the intro), the checkpoint is driven along the
expert's path with its vaults built from its own outputs, as at inference
(policy_step.py, with the robot's state when the config declares one). At
each decision step (decision.py: the first steps after the intro whose goal
is one of the look-alikes, before the arm's approach gives the answer away)
it samples the action chunk (seeded DDIM, the config's CFG), un-normalises
it and takes the candidate nearest to the chunk's last target (absolute
actions; for delta actions the fingertip plus the chunk's summed motion) as
the policy's choice. The same chunk sampled from Z_action computed without
the memory (no memory tokens; for memory.gate tanh, the gates closed) says
what the memory changed. Chance is the mean of 1 / candidates.

With --heads (a train.py state.pt from --memory-pointer-weight) it also
gives the decision accuracy of that run's memory pointer: whether the
memory path carries the answer at all, whatever the LLM does with it.

Usage: /usr/bin/python3 training/lab/decision_probe.py --checkpoint runs/m28_gate/checkpoint \\
           --data data/r25/val [--heads runs/m28_gate/state.pt] [--out probe.json]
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

from eval_open_loop import load_checkpoint  # noqa: E402
from lamem_ref.config import action_representation, state_dim  # noqa: E402
from lamem_ref.tokenizer import PromptTokenizer  # noqa: E402
from lamem_train import action_space, data, policy_step  # noqa: E402
from lamem_train.decision import CANDIDATE_KIND, candidates, decision_steps  # noqa: E402
from lamem_train.grad_vault import GradVault  # noqa: E402
from lamem_train.sampling import sample_chunk  # noqa: E402
from memory_probe import load_pointer  # noqa: E402


def unnormalize(x, stats):
    """The inverse of data.Normalizer on the dimensions it normalises."""
    a = next(iter(stats.values()))["action"]
    q01, q99 = torch.tensor(a["q01"]), torch.tensor(a["q99"])
    mask = torch.tensor(a["mask"], dtype=torch.bool)
    return torch.where(mask, (x + 1) / 2 * (q99 - q01) + q01, x)


def target_xy(chunk, tip, representation):
    """Where the chunk leads the fingertip: its last target (absolute) or the tip plus its motion (delta)."""
    if representation == "absolute":
        return chunk[-1, :2]
    return tip[:2] + chunk[:, :2].sum(0)


def choice(chunk, tip, representation, objects, cands):
    xy = target_xy(chunk, tip, representation)
    return cands[int(torch.stack([(objects[c, 4:6] - xy).norm() for c in cands]).argmin())]


@torch.no_grad()
def probe(model, cfg, mode, stats, episodes, tok, n_decision, memory_pointer, seed=7):
    rep = action_representation(cfg)
    snorm = action_space.StateNormalizer(stats) if state_dim(cfg) else None
    out = {}
    for ei, ep in enumerate(episodes):
        if ep.task not in CANDIDATE_KIND:
            continue
        dec = set(decision_steps(ep, n_decision))
        acc = out.setdefault(ep.task, dict(episodes=0, decision_steps=0, chosen=0.0, chosen_without_memory=0.0,
                                           changed=0.0, chance=0.0, memory_pointer=0.0))
        acc["episodes"] += 1
        ids = tok.encode(ep.instruction)
        q = action_space.observation_states(ep)
        states = snorm(q) if snorm else None
        short, long_ = GradVault(cfg.memory.capacity), GradVault(cfg.memory.capacity)
        for t in range(len(ep)):
            trace = {}
            s = states[t] if states is not None else None
            z, extra = policy_step.step(model, cfg, mode, short, long_, t, ep.images[t], ids, trace, s)
            if t not in dec:
                continue
            found = candidates(ep, t)
            g, cands = found
            obj = ep.objects[t]
            s_t = model.state_projector(s)[None] if s is not None else None
            z0 = model.weaver(model.llm, ids, trace["x_t"], None, None, s_t=s_t)
            seed_t = seed * 1000003 + ei * 1009 + t
            scale = cfg.action_expert.cfg_scale
            a = unnormalize(sample_chunk(model.action_expert, z, extra, seed_t, scale).clamp(-1, 1), stats)
            a0 = unnormalize(sample_chunk(model.action_expert, z0, None, seed_t, scale).clamp(-1, 1), stats)
            pick, pick0 = choice(a, q[t], rep, obj, cands), choice(a0, q[t], rep, obj, cands)
            acc["decision_steps"] += 1
            acc["chosen"] += float(pick == g)
            acc["chosen_without_memory"] += float(pick0 == g)
            acc["changed"] += float(pick != pick0)
            acc["chance"] += 1.0 / len(cands)
            if memory_pointer is not None and trace.get("memory") is not None:
                from lamem_train import perception
                grid = cfg.image_size // cfg.vision[0].patch
                cells, _ = perception._cell(obj[cands, 2:4], cfg.image_size, grid)
                logits = memory_pointer(trace["memory"][None], trace["x_t"][None])[0]
                acc["memory_pointer"] += float(cands[int(logits[cells].argmax())] == g)
    for r in out.values():
        for k in ("chosen", "chosen_without_memory", "changed", "chance", "memory_pointer"):
            r[k] /= max(1, r["decision_steps"])
    return out


def gates(model):
    """tanh of each layer's memory gates (memory.gate tanh), or None."""
    if not getattr(model.llm, "gated", False):
        return None
    return [[round(float(v), 4) for v in torch.tanh(layer.self_attn.memory_gate)] for layer in model.llm.layers]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--heads", default="", help="train.py state.pt holding the memory pointer")
    ap.add_argument("--decision-steps", type=int, default=3)
    ap.add_argument("--open-gates", action="store_true",
                    help="memory.gate tanh: score with every gate open (tanh g = 1, what train.py --open-gate-weight trains)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default="")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    try:
        model, cfg, mode, variant, stats, tok_path = load_checkpoint(args.checkpoint)
        episodes = data.load_episodes(args.data, cfg.image_size)
        tok = PromptTokenizer(tok_path, cfg.llm.max_instruction_tokens)
        if args.open_gates:
            if not getattr(model.llm, "gated", False):
                raise ValueError("--open-gates needs a checkpoint with memory.gate tanh")
            with torch.no_grad():
                for layer in model.llm.layers:
                    layer.self_attn.memory_gate.fill_(20.0)  # tanh = 1 in float32
        mp = load_pointer(args.heads, cfg.llm.hidden, "memory_pointer", required=False) if args.heads else None
        res = probe(model, cfg, mode, stats, episodes, tok, args.decision_steps, mp)
    except (OSError, ValueError, KeyError, RuntimeError) as e:
        sys.exit(f"decision_probe.py: {type(e).__name__}: {e}")
    if not res:
        sys.exit(f"decision_probe.py: {args.data} holds no {'/'.join(CANDIDATE_KIND)} episode")
    print(f"{variant} ({args.checkpoint}) on {args.data}; gates tanh(g): {gates(model)}")
    print(f"{'task':<8} {'eps':>4} {'steps':>6} {'chosen':>8} {'w/o memory':>11} {'changed':>8} {'chance':>7} "
          f"{'mem pointer':>12}")
    for task, r in res.items():
        print(f"{task:<8} {r['episodes']:>4} {r['decision_steps']:>6} {r['chosen']:>8.3f} "
              f"{r['chosen_without_memory']:>11.3f} {r['changed']:>8.3f} {r['chance']:>7.3f} "
              f"{r['memory_pointer'] if mp is not None else float('nan'):>12.3f}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(dict(variant=variant, checkpoint=args.checkpoint, data=args.data, gates=gates(model),
                           results=res), f, indent=2)


if __name__ == "__main__":
    main()
