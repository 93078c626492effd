#!/usr/bin/python3
"""Where along the memory path is a memory task's answer lost? (training/notebook/results-recipes-1-19.md, "Eighth recipe")

memory_probe.py shows that the seeker retrieves the intro and that Z_action
still does not know the answer. This tool follows the answer stage by stage
with linear probes. On `cue` (which of three identical bowls the lamp lit)
and `hidden` (which identical cup the ball rolled under) the answer is a
class: the rank, left to right in the image, of the right candidate among
the candidates. The checkpoint is driven along each expert demonstration
(vaults built as at inference, policy_step.py); per episode it collects

  intro X_t     the candidates' patch tokens of X_t, averaged over the intro,
                concatenated left to right (the answer is in view here)
  intro X_t mean  the same frames' tokens averaged over all patches (how
                much survives losing the patch layout)
  intro C_s     the curator's compressed tokens C_s(X_t) of those frames
                (eq. 3), averaged over the intro, flattened: what the
                short-term vault stores before any merge
  retrieved     at the decision (the first step after the intro whose goal
                is a candidate), the mean of the retrieved short-term values
                (C_s(X_t) of eq. 3, as stored) and, separately, long-term values
  M_short, M_long  the condensed memory tokens there (eq. 8), token mean
  Z_action      the action tokens there (eq. 9), token mean
  decision X_t  the frame there, token mean (what a memory-free model sees)

and fits a multinomial logistic regression per feature on the first
--train episodes of each task, scoring the rest (standardised features, L2,
LBFGS). Accuracy near the majority class means the stage does not carry the
answer in a linearly readable form.

Usage: /usr/bin/python3 training/lab/answer_probe.py --checkpoint runs/m1_full/checkpoint --data data/probe_lin \\
           [--train 100]
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # training/
from lamem_train import runtime_env  # noqa: E402

if __name__ == "__main__":
    runtime_env.ensure()

import json  # noqa: E402

import torch  # noqa: E402

from eval_open_loop import load_inputs, tool_arguments  # noqa: E402
from lamem_train import perception, policy_step  # noqa: E402
from lamem_train.decision import CANDIDATE_KIND, goal_object  # noqa: E402
from lamem_train.grad_vault import GradVault  # noqa: E402

FEATURES = ("intro X_t", "intro X_t mean", "intro C_s", "retrieved short", "retrieved long", "M_short", "M_long", "Z_action", "decision X_t")


@torch.no_grad()
def collect(model, cfg, mode, episodes, tok):
    """-> {task: (features {name: [N, D]}, labels [N], n_classes)}."""
    grid = cfg.image_size // cfg.vision[0].patch
    rows = {}
    for ep in episodes:
        kind = CANDIDATE_KIND.get(ep.task)
        if kind is None or ep.objects is None or ep.states is None:
            continue
        ids = tok.encode(ep.instruction)
        short, long_ = GradVault(cfg.memory.capacity), GradVault(cfg.memory.capacity)
        intro_x, intro_c = [], []
        for t in range(len(ep)):
            trace = {}
            z, _ = policy_step.step(model, cfg, mode, short, long_, t, ep.images[t], ids, trace)
            if bool(ep.in_intro[t]):
                intro_x.append(trace["x_t"])
                intro_c.append(model.curator(trace["x_t"]))
                continue
            obj = ep.objects[t]
            g = goal_object(obj, ep.states[t])
            if g is None or int(obj[g, 0]) != kind:
                continue
            cands = sorted((i for i in range(len(obj)) if int(obj[i, 0]) == kind and obj[i, 8] < 0.5),
                           key=lambda i: float(obj[i, 2]))
            if g not in cands or not intro_x:
                break
            cells, _ = perception._cell(obj[cands, 2:4], cfg.image_size, grid)
            xi = torch.stack(intro_x).mean(0)
            ret = trace.get("retrieved", {})
            mean_of = lambda units: (torch.cat([u["value"] for u in units]).mean(0) if units
                                     else z.new_zeros(z.shape[1]))
            n_mem_s = cfg.memory.n_short_latents if cfg.memory.use_short else 0  # [M_short; M_long], eq. 8
            mem = trace.get("memory")
            ms = mem[:n_mem_s].mean(0) if mem is not None and n_mem_s else z.new_zeros(z.shape[1])
            ml = mem[n_mem_s:].mean(0) if mem is not None and len(mem) > n_mem_s else z.new_zeros(z.shape[1])
            f = {"intro X_t": xi[cells].flatten(), "intro X_t mean": xi.mean(0),
                 "intro C_s": torch.stack(intro_c).mean(0).flatten(), "retrieved short": mean_of(ret.get("short", [])),
                 "retrieved long": mean_of(ret.get("long", [])), "M_short": ms, "M_long": ml,
                 "Z_action": z.mean(0), "decision X_t": trace["x_t"].mean(0)}
            rows.setdefault((ep.task, len(cands)), []).append((f, cands.index(g)))
            break
    out = {}
    for (task, n), r in rows.items():
        if task in out and len(out[task][1]) >= len(r):
            continue  # keep the commonest candidate count per task (the concatenated intro feature needs one)
        feats = {k: torch.stack([f[k] for f, _ in r]) for k in FEATURES}
        out[task] = (feats, torch.tensor([y for _, y in r]), n)
    return out


def fit_score(x, y, n_classes, n_train, l2=1e-2):
    """Multinomial logistic regression on x[:n_train] -> accuracy on x[n_train:]."""
    if float(x.abs().max()) == 0:
        return float("nan")
    mu, sd = x[:n_train].mean(0), x[:n_train].std(0) + 1e-6
    x = (x - mu) / sd
    w = torch.zeros(x.shape[1], n_classes, requires_grad=True)
    b = torch.zeros(n_classes, requires_grad=True)
    opt = torch.optim.LBFGS([w, b], max_iter=200, line_search_fn="strong_wolfe")

    def closure():
        opt.zero_grad()
        loss = torch.nn.functional.cross_entropy(x[:n_train] @ w + b, y[:n_train]) + l2 * (w ** 2).sum()
        loss.backward()
        return loss

    opt.step(closure)
    with torch.no_grad():
        return float(((x[n_train:] @ w + b).argmax(-1) == y[n_train:]).float().mean())


def main():
    ap = tool_arguments()
    ap.add_argument("--train", type=int, default=100, help="episodes per task to fit on; the rest are scored")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    model, cfg, mode, variant, _, tok, episodes = load_inputs(args.checkpoint, args.data, 0, "answer_probe.py")
    res = {}
    for task, (feats, y, n) in collect(model, cfg, mode, episodes, tok).items():
        if len(y) <= args.train:
            sys.exit(f"answer_probe.py: {task}: {len(y)} usable episodes, need more than --train {args.train}")
        test = y[args.train:]
        majority = float((test == torch.bincount(y[:args.train], minlength=n).argmax()).float().mean())
        res[task] = dict(episodes=len(y), candidates=n, test=len(test), majority=majority,
                         accuracy={k: fit_score(v, y, n, args.train) for k, v in feats.items()})
    print(f"{variant} ({args.checkpoint}) on {args.data}: held-out accuracy of a linear probe for the answer")
    print(f"{'task':<8} {'test':>5} {'cands':>5} {'majority':>9} " + " ".join(f"{k:>15}" for k in FEATURES))
    for task, r in res.items():
        print(f"{task:<8} {r['test']:>5} {r['candidates']:>5} {r['majority']:>9.3f} " +
              " ".join(f"{r['accuracy'][k]:>15.3f}" for k in FEATURES))
    if args.out:
        with open(args.out, "w") as f:
            json.dump(dict(variant=variant, checkpoint=args.checkpoint, data=args.data, results=res), f, indent=2)


if __name__ == "__main__":
    main()
