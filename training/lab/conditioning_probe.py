#!/usr/bin/env python3
"""Does a trained checkpoint's action expert use its condition at all?

For every step of the given demonstrations it computes the policy's
Z_action (vaults built from the model's own outputs, as at inference) and
then the diffusion loss of eq. 10 on the same (timestep, noise) draws with
three conditions:

  true      the step's own Z_action (and extra tokens for the ablations)
  shuffled  Z_action of another, randomly chosen step (another episode/task)
  null      the learned null condition z_embedder.uncondition (CFG)

If true ~ shuffled ~ null, the DiT has learned only the unconditional action
distribution and ignores what the VLM (and the memory) tells it: closed-loop
success is then at the floor whatever the memory does. It also reports how
much Z_action varies across steps (std over steps, averaged over
dimensions) relative to its magnitude.

  /usr/bin/python3 training/lab/conditioning_probe.py --checkpoint runs/full/checkpoint --data data/val \
      [--draws 8] [--episodes 7]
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

import eval_open_loop  # noqa: E402
from lamem_ref.ablations import dit_forward  # noqa: E402
from lamem_ref.action_expert import alphas_cumprod  # noqa: E402
from lamem_train import perception, policy_step  # noqa: E402
from lamem_train.grad_vault import GradVault  # noqa: E402


@torch.no_grad()
def probe(model, cfg, mode, episodes, norm, tok, draws, seed=0, heads=None):
    zs, extras, targets, xs, states, dense = [], [], [], [], [], []
    for ep in episodes:
        ids = tok.encode(ep.instruction)
        short, long_ = GradVault(cfg.memory.capacity), GradVault(cfg.memory.capacity)
        target = norm(ep.chunks)
        for t in range(len(ep)):
            trace = {}
            z, extra = policy_step.step(model, cfg, mode, short, long_, t, ep.images[t], ids, trace)
            zs.append(z)
            extras.append(extra)
            targets.append(target[t])
            xs.append(trace["x_t"])
        if heads is not None:
            if ep.states is None:
                sys.exit(f"conditioning_probe.py: --state-heads needs demos recorded with Step.state")
            states.append(perception.targets(ep.states))
            if "patches" in heads and ep.objects is not None:
                grid = cfg.image_size // cfg.vision[0].patch
                dense.append(perception.patch_targets(ep.objects, ep.pixels, cfg.image_size, grid, ep.states))
    z_all = torch.stack(zs)
    gen = torch.Generator().manual_seed(seed)
    perm = torch.randperm(len(zs), generator=gen)
    dit = model.action_expert
    abar = torch.tensor(alphas_cumprod(cfg.action_expert.train_steps), dtype=torch.float32)
    loss = dict(true=0.0, shuffled=0.0, null=0.0)
    for i in range(len(zs)):
        j = int(perm[i])
        for _ in range(draws):
            n = int(torch.randint(abar.shape[0], (1,), generator=gen))
            eps = torch.randn(targets[i].shape, generator=gen)
            a_n = abar[n].sqrt() * targets[i] + (1 - abar[n]).sqrt() * eps
            loss["true"] += float(((dit_forward(dit, a_n, n, zs[i], extras[i]) - eps) ** 2).mean())
            loss["shuffled"] += float(((dit_forward(dit, a_n, n, zs[j], extras[j]) - eps) ** 2).mean())
            loss["null"] += float(((dit(a_n, n, dit.z_embedder.uncondition) - eps) ** 2).mean())
    k = len(zs) * draws
    out = dict(steps=len(zs), z_std_over_steps=float(z_all.std(0).mean()), z_mean_abs=float(z_all.abs().mean()),
               **{f"loss_{c}": v / k for c, v in loss.items()})
    if heads is not None:  # how much of the true state X_t and Z_action carry (perception.py heads of stage 2)
        s = torch.cat(states)
        out["state_from_x_t"] = perception.report(torch.stack([heads["x_t"](x) for x in xs]), s)
        out["state_from_z_action"] = perception.report(torch.stack([heads["z_action"](z) for z in zs]), s)
        if dense and len(dense) == len(episodes):  # the dense heads (train.py --dense-weight)
            tg = {k: torch.cat([d[k] for d in dense]) for k in dense[0]}
            out["patches"] = perception.patch_report(torch.stack(xs), tg, heads["patches"], cfg.vision[0].patch * 1.0,
                                                     torch.stack(zs), heads["pointer"])
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--episodes", type=int, default=0, help="first N episodes only (0: all)")
    ap.add_argument("--draws", type=int, default=8, help="(timestep, noise) draws per step")
    ap.add_argument("--state-heads", default="",
                    help="a train.py --state-weight run's state.pt: also report what its perception heads read "
                         "from X_t and Z_action (fingertip cm, flags, waypoint offset cm)")
    ap.add_argument("--out", default="")
    args = ap.parse_args()
    torch.set_num_threads(1)
    model, cfg, mode, variant, norm, tok, episodes = eval_open_loop.load_inputs(args.checkpoint, args.data,
                                                                                args.episodes, "conditioning_probe.py")
    heads = None
    if args.state_heads:
        try:
            st = torch.load(args.state_heads)
            heads = torch.nn.ModuleDict({k: perception.StateReadout(cfg.llm.hidden) for k in ("x_t", "z_action")})
            if any(k.startswith("patches.") for k in st["perception_heads"]):
                heads["patches"] = perception.PatchReadout(cfg.llm.hidden)
                heads["pointer"] = perception.GoalPointer(cfg.llm.hidden)
            heads.load_state_dict(st["perception_heads"])
        except Exception as e:  # missing, foreign or head-less state
            sys.exit(f"conditioning_probe.py: --state-heads {args.state_heads}: {type(e).__name__}: {e}")
    r = probe(model, cfg, mode, episodes, norm, tok, args.draws, heads=heads)
    print(f"{variant} ({args.checkpoint}) on {args.data}: {r['steps']} steps x {args.draws} draws")
    print(f"  Z_action std over steps {r['z_std_over_steps']:.4f} (mean |Z| {r['z_mean_abs']:.4f})")
    print(f"  eps-MSE with the true condition {r['loss_true']:.4f}, a shuffled one {r['loss_shuffled']:.4f}, "
          f"the null one {r['loss_null']:.4f}")
    for k in ("state_from_x_t", "state_from_z_action", "patches"):
        if k in r:
            print(f"  {k}: " + ", ".join(f"{n} {v:.3f}" for n, v in r[k].items()))
    if args.out:
        with open(args.out, "w") as f:
            json.dump(dict(variant=variant, checkpoint=args.checkpoint, data=args.data, **r), f, indent=2)


if __name__ == "__main__":
    main()
