#!/usr/bin/python3
"""The per-frame policy stage: towers, projector, state projector, LLaMA,
weaver and action expert trained together on single frames, the weaver's
sequence without memory tokens, S_t = [BOS; X_t; s_t; I; Q_action] (eq. 9),
and the action expert's diffusion loss on the frame's chunk (eq. 10).

  /usr/bin/python3 training/train_policy.py --data data/tt --val data/val \\
      --init training/bases/dag_h/state.pt --minutes 60 --out runs/policy [--resume]
  ... --export checkpoints/<name>   (writes the EMA weights as a checkpoint)

What it does that the earlier stages did not (Diffusion Policy, DiT):
  * the robot's state q_t as a token of S_t (config "state"), normalised
    with the data's mean / std (dataset_statistics.json "state");
  * the action rows in the declared representation (--representation,
    config "action_space"; lamem_train/action_space.py), rotation dims 0;
  * one diffusion timestep per sample and --repeats draws per frame;
  * a cosine learning-rate schedule after a linear warmup, over the budget;
  * an exponential moving average of the weights (--ema), which is what is
    evaluated and exported.

Batches are frames whose prompts have one length (functorch.vmap needs one
shape); intro frames (the arm ignores actions) are left out. Resumable
(<out>/state.pt, same settings; the budget may grow). With --val, the
held-out first-action error of the EMA model's DDIM sample (cm, gripper
accuracy) every --val-every iterations and at the end (run.json).
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lamem_train import runtime_env  # noqa: E402

if __name__ == "__main__":
    runtime_env.ensure()

import argparse  # noqa: E402
import copy  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import torch  # noqa: E402
from functorch import vmap  # noqa: E402  (torch 1.13: torch.func does not exist yet)

from lamem_ref.action_expert import alphas_cumprod, ddim_timesteps, unnormalize  # noqa: E402
from lamem_ref.config import load_config, state_dim  # noqa: E402
from lamem_ref.tokenizer import PromptTokenizer  # noqa: E402
from lamem_train import action_space, curves, data, run_dir  # noqa: E402
from lamem_train.build_model import build  # noqa: E402
from lamem_train.progress import Progress  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIXED = ("data", "config", "batch", "lr", "warmup", "weight_decay", "seed", "init", "representation", "repeats",
         "p_uncond", "ema", "no_state", "schedule_steps", "stats", "train_only")
OPTIONAL = {"schedule_steps": 0, "stats": "", "train_only": ""}  # absent from states of older runs
TRAINED = ("vision.", "projector.", "state_projector.", "llm.", "weaver.", "action_expert.")


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="demonstrations (docs/DATA.md): a file or a directory of them")
    ap.add_argument("--val", default="", help="held-out demonstrations for the error report")
    ap.add_argument("--out", required=True)
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--steps", type=int, default=0, help="iteration budget (and/or --minutes)")
    ap.add_argument("--minutes", type=float, default=0.0)
    ap.add_argument("--config", default=os.path.join(ROOT, "configs/tiny.json"))
    ap.add_argument("--init", default="", help="a state.pt whose 'model' weights to start from (strict=False)")
    ap.add_argument("--representation", default="absolute", choices=["absolute", "delta"])
    ap.add_argument("--no-state", action="store_true", help="train without the state token (a probe row)")
    ap.add_argument("--tokenizer", default=os.path.join(ROOT, "checkpoints/tiny-untrained/tokenizer.model"))
    ap.add_argument("--stats", default="",
                    help="dataset_statistics.json to normalise with (default: computed from --data); a fine-tune of "
                         "a checkpoint keeps the checkpoint's, so its parts still fit the ones it was trained with")
    ap.add_argument("--train-only", default="",
                    help="comma-separated parts to train (" + ", ".join(t.rstrip(".") for t in TRAINED) + "); "
                         "the rest stay at their --init values (needs --init)")
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--repeats", type=int, default=4, help="diffusion draws per frame")
    ap.add_argument("--p-uncond", type=float, default=0.1, help="probability of the null condition (CFG)")
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--warmup", type=int, default=100)
    ap.add_argument("--schedule-steps", type=int, default=0,
                    help="the cosine runs over this many iterations whatever the budget (a stage stopped early "
                         "and resumed follows one schedule); 0: over the budget")
    ap.add_argument("--weight-decay", type=float, default=0.01)
    ap.add_argument("--ema", type=float, default=0.999, help="EMA decay (0 = no EMA)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--bf16", action="store_true",
                    help="bfloat16 autocast for the forward pass (weights, optimizer and EMA stay float32): "
                         "about 3x faster on CPUs with AVX512-BF16")
    ap.add_argument("--val-every", type=int, default=500)
    ap.add_argument("--export", default="", help="write the EMA model as a checkpoint directory and exit")
    ap.add_argument("--note", default="", help="config note of the exported checkpoint")
    ap.add_argument("--name", default="", help="config name of the exported checkpoint (default <config>-policy)")
    args = ap.parse_args(argv)
    if not args.export and args.steps <= 0 and args.minutes <= 0:
        ap.error("give a budget: --steps and/or --minutes")
    parts = [p.strip() for p in args.train_only.split(",") if p.strip()]
    known = [t.rstrip(".") for t in TRAINED]
    if any(p not in known for p in parts):
        ap.error(f"--train-only: {[p for p in parts if p not in known][0]} is not one of {', '.join(known)}")
    if parts and not args.init:
        ap.error("--train-only needs --init (the frozen parts keep its weights)")
    return args


def trained_prefixes(args):
    """What the optimizer updates: TRAINED, or the --train-only parts of it."""
    parts = [p.strip() for p in args.train_only.split(",") if p.strip()]
    return tuple(p + "." for p in parts) if parts else TRAINED


def policy_config(cfg_path, representation, with_state):
    """The config this stage trains: the file's, plus the declared state and
    action space, memory switched off (this stage sees no vault)."""
    cfg = load_config(cfg_path)
    raw = copy.deepcopy(cfg.raw)
    if with_state:
        raw["state"] = dict(action_space.TABLETOP_STATE)
    else:
        raw.pop("state", None)
    raw["action_space"] = dict(action_space.ABSOLUTE if representation == "absolute" else action_space.DELTA)
    raw["memory"] = dict(raw["memory"], use_short=False, use_long=False)
    tmp = json.loads(json.dumps(raw))
    from lamem_ref.config import _ns
    out = _ns(tmp)
    out.raw = tmp
    return out


class Frames:
    """Every non-intro frame of a set of episodes: images, q_t, normalised
    chunks, prompt ids grouped by length."""

    def __init__(self, episodes, tok, representation, stats=None, name="demos"):
        qs = [action_space.observation_states(e) for e in episodes]
        chunks = [action_space.convert_chunks(e.chunks, q[:, :3], representation) for e, q in zip(episodes, qs)]
        intro = [e.in_intro for e in episodes]
        self.stats = stats or action_space.statistics(chunks, intro, qs, name, representation)
        norm = data.Normalizer(self.stats)
        snorm = action_space.StateNormalizer(self.stats)
        keep = [~i for i in intro]
        self.images = torch.cat([e.images[k] for e, k in zip(episodes, keep)])
        self.q = torch.cat([snorm(q[k]) for q, k in zip(qs, keep)])
        self.q_raw = torch.cat([q[k] for q, k in zip(qs, keep)])
        self.raw = torch.cat([c[k] for c, k in zip(chunks, keep)])
        self.chunks = norm(self.raw)
        by_len, base = {}, 0
        for e, k in zip(episodes, keep):
            n = int(k.sum())
            ids = tok.encode(e.instruction)
            by_len.setdefault(len(ids), []).append((torch.arange(base, base + n), ids))
            base += n
        self.groups = {L: (torch.cat([f for f, _ in g]),
                           torch.cat([torch.tensor(ids, dtype=torch.long).expand(len(f), -1) for f, ids in g]))
                       for L, g in sorted(by_len.items())}

    def __len__(self):
        return len(self.images)


def timestep_embedding(t, dim=256, max_period=10000):
    """Batched lamem_ref.action_expert.timestep_embedding: t [B] -> [B, dim]."""
    half = dim // 2
    freqs = torch.exp(-math.log(max_period) * torch.arange(0, half, dtype=torch.float32) / half)
    args = t.to(torch.float32)[:, None] * freqs[None]
    return torch.cat([torch.cos(args), torch.sin(args)], dim=-1)


def dit_eps(dit, x, temb, z):
    """DiT.forward (lamem_ref/action_expert.py) with the timestep embedding
    given, so that vmap can give every sample its own timestep."""
    prefix = dit.z_embedder.linear(z) + dit.t_embedder.mlp(temb)
    s = torch.cat([prefix, dit.x_embedder.linear(x)], 0) + dit.positional_embedding
    for blk in dit.blocks:
        s = blk(s)
    return dit.final_layer.linear(dit.final_layer.norm_final(s))[-dit.ac.horizon:]


class Policy:
    """The model's per-frame path, batched with vmap."""

    def __init__(self, model, with_state):
        self.m = model
        self.with_state = with_state

    def z(self, images, q, ids):
        m = self.m

        def one(img, qq, i):
            x = m.projector(torch.cat([v(img) for v in m.vision], -1))
            s = m.state_projector(qq)[None] if self.with_state else None
            return m.weaver(m.llm, i, x, s_t=s)
        return vmap(one)(images, q, ids)

    def eps(self, a_n, t, z):
        return vmap(lambda a, e, c: dit_eps(self.m.action_expert, a, e, c))(a_n, timestep_embedding(t), z)


@torch.no_grad()
def ddim_batch(policy, z, seed):
    """Deterministic DDIM (eta 0) for a batch of conditions, cfg_scale from the config."""
    dit = policy.m.action_expert
    ac = dit.ac
    ab = alphas_cumprod(ac.train_steps)
    steps = ddim_timesteps(ac.train_steps, ac.inference_steps)
    g = torch.Generator().manual_seed(seed)
    x = torch.randn((z.shape[0], ac.horizon, ac.action_dim), generator=g)
    for i, t in enumerate(steps):
        tt = torch.full((z.shape[0],), t)
        eps = policy.eps(x, tt, z)
        if ac.cfg_scale != 1.0:
            eps_u = policy.eps(x, tt, dit.z_embedder.uncondition.expand_as(z))
            eps = eps_u + ac.cfg_scale * (eps - eps_u)
        a_prev = ab[steps[i + 1]] if i + 1 < len(steps) else 1.0
        x0 = (x - math.sqrt(1.0 - ab[t]) * eps) / math.sqrt(ab[t])
        x = x0 * math.sqrt(a_prev) + eps * math.sqrt(1.0 - a_prev)
    return x


@torch.no_grad()
def evaluate(policy, val, stats, n=256):
    """Held-out error of the sampled chunk, un-normalised, as fingertip
    positions (delta rows summed from the recorded fingertip, so both
    representations are compared on one scale): rows 0 and 7 (cm), and the
    first gripper command's accuracy."""
    a = next(iter(stats.values()))["action"]
    g = torch.Generator().manual_seed(4242)
    pick = torch.randperm(len(val), generator=g)[:n]
    errs0, errs8, grip = [], [], []
    for frames_g, ids_g in val.groups.values():
        sel = [i for i, f in enumerate(frames_g.tolist()) if f in set(pick.tolist())]
        for j in range(0, len(sel), 64):
            s = torch.tensor(sel[j:j + 64], dtype=torch.long)
            f = frames_g[s]
            z = policy.z(val.images[f], val.q[f], ids_g[s])
            x = ddim_batch(policy, z, 7)
            pred = torch.stack([unnormalize(xi, a["q01"], a["q99"], a["mask"]) for xi in x])
            true = val.raw[f]
            if a.get("representation", "delta") == "delta":  # compare where the fingertip would be
                tip = val.q_raw[f][:, None, :3]
                pred, true = pred.clone(), true.clone()
                pred[..., :3] = tip + pred[..., :3].cumsum(1)
                true[..., :3] = tip + true[..., :3].cumsum(1)
            errs0.append((pred[:, 0, :3] - true[:, 0, :3]).norm(dim=-1))
            errs8.append((pred[:, 7, :3] - true[:, 7, :3]).norm(dim=-1))
            grip.append((pred[:, 0, 6] == true[:, 0, 6]).float())
    return dict(row0_cm=100 * float(torch.cat(errs0).mean()), row7_cm=100 * float(torch.cat(errs8).mean()),
                gripper_acc=float(torch.cat(grip).mean()), frames=int(len(pick)))


def lr_at(args, it, elapsed):
    """Linear warmup, then cosine to 10 % over --schedule-steps, else over the
    budget (the larger fraction of --steps or --minutes spent)."""
    if it < args.warmup:
        return args.lr * (it + 1) / args.warmup
    if args.schedule_steps:
        frac = it / args.schedule_steps
    else:
        frac = max(it / args.steps if args.steps else 0.0, elapsed / (60 * args.minutes) if args.minutes else 0.0)
    return args.lr * (0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * min(1.0, frac))))


def main(argv=None):
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    with_state = not args.no_state
    cfg = policy_config(args.config, args.representation, with_state)
    tok = PromptTokenizer(args.tokenizer, cfg.llm.max_instruction_tokens)
    if args.export:
        return export(args, cfg, tok)
    state_path, state = run_dir.open_run(args, "train_policy.py", FIXED, OPTIONAL)
    try:
        train = Frames(data.load_episodes(args.data, cfg.image_size), tok, args.representation,
                       stats=data.load_statistics(args.stats) if args.stats else None, name="lamem_tabletop")
        val = Frames(data.load_episodes(args.val, cfg.image_size), tok, args.representation,
                     stats=train.stats) if args.val else None
        init = run_dir.load_init(args.init) if args.init and not state else None
    except (OSError, ValueError, KeyError, RuntimeError) as e:
        sys.exit(f"train_policy.py: {type(e).__name__}: {e}")
    model = build(cfg, None, args.seed)
    if with_state:  # starts as a small perturbation of the memory-free base's sequence
        torch.nn.init.normal_(model.state_projector.weight, std=0.02)
        torch.nn.init.zeros_(model.state_projector.bias)
    if init is not None:
        missing, unexpected = model.load_state_dict(init["model"], strict=False)
        print(f"train_policy.py: init from {args.init}: {len(init['model'])} tensors, "
              f"new {sorted({k.split('.')[0] for k in missing})}", file=sys.stderr)
    trained = trained_prefixes(args)
    for n, p in model.named_parameters():
        p.requires_grad_(n.startswith(trained))
    params = [p for n, p in model.named_parameters() if n.startswith(trained)]
    names = [n for n, _ in model.named_parameters() if n.startswith(trained)]
    ema = [p.detach().clone() for p in params]
    opt = torch.optim.AdamW(params, lr=args.lr, weight_decay=args.weight_decay)
    it, elapsed0, rows, reports = 0, 0.0, [], []
    if state:
        model.load_state_dict(state["model"], strict=False)
        ema = [state["ema"][n] for n in names]
        opt.load_state_dict(state["opt"])
        it, elapsed0, rows, reports = state["iteration"], state["elapsed_s"], state["rows"], state["reports"]
    policy = Policy(model, with_state)
    abar = torch.tensor(alphas_cumprod(cfg.action_expert.train_steps), dtype=torch.float32)

    def with_ema(fn):
        live = [p.detach().clone() for p in params]
        with torch.no_grad():
            for p, e in zip(params, ema):
                p.copy_(e)
        try:
            return fn()
        finally:
            with torch.no_grad():
                for p, v in zip(params, live):
                    p.copy_(v)

    def save():
        keep = {k: v for k, v in model.state_dict().items() if k.startswith(TRAINED)}
        torch.save(dict(model=keep, ema=dict(zip(names, ema)), opt=opt.state_dict(), iteration=it,
                        elapsed_s=elapsed, rows=rows, reports=reports, stats=train.stats,
                        config=cfg.raw, args=vars(args)), state_path + ".tmp")
        os.replace(state_path + ".tmp", state_path)

    sizes = torch.tensor([len(f) for f, _ in train.groups.values()], dtype=torch.float)
    groups = list(train.groups.values())

    def batch_loss(gen):
        frames_g, ids_g = groups[int(torch.multinomial(sizes, 1, generator=gen))]
        pick = torch.randint(len(frames_g), (args.batch,), generator=gen)
        idx = frames_g[pick]
        z = policy.z(train.images[idx], train.q[idx], ids_g[pick])
        r = args.repeats
        a0 = train.chunks[idx].repeat(r, 1, 1)
        zz = z.repeat(r, 1, 1)
        t = torch.randint(abar.shape[0], (a0.shape[0],), generator=gen)
        eps = torch.randn(a0.shape, generator=gen)
        ab = abar[t][:, None, None]
        a_n = ab.sqrt() * a0 + (1 - ab).sqrt() * eps
        null = (torch.rand(a0.shape[0], generator=gen) < args.p_uncond)[:, None, None]
        c = torch.where(null, model.action_expert.z_embedder.uncondition.expand_as(zz), zz)
        return torch.mean((policy.eps(a_n, t, c).float() - eps) ** 2)

    print(f"train_policy.py: {len(train)} frames from {args.data} ({args.representation} actions, "
          f"state {'on' if with_state else 'off'}), batch {args.batch} x {args.repeats}, from iteration {it}",
          file=sys.stderr, flush=True)
    gen = torch.Generator()
    bar = Progress(args.steps, args.minutes * 60, it, elapsed0)
    t0, elapsed, last_save = time.time(), elapsed0, time.time()
    while not ((args.steps and it >= args.steps) or (args.minutes and elapsed >= args.minutes * 60)):
        gen.manual_seed(args.seed * 1000003 + it)  # iteration i's draws depend on (seed, i) only: resumes exactly
        lr = lr_at(args, it, elapsed)
        for g in opt.param_groups:
            g["lr"] = lr
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=args.bf16):
            loss = batch_loss(gen)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, 1.0)
        opt.step()
        it += 1
        d = min(args.ema, (1 + it) / (10 + it)) if args.ema > 0 else 0.0
        with torch.no_grad():
            for p, e in zip(params, ema):
                e.mul_(d).add_(p.detach(), alpha=1 - d)
        elapsed = elapsed0 + time.time() - t0
        if not math.isfinite(float(loss)):
            sys.exit(f"train_policy.py: loss is {float(loss)} at iteration {it}")
        rows.append((it, round(elapsed, 2), float(loss), args.batch, lr))
        bar.update(it, curves.ema([r_[2] for r_ in rows[-200:]])[-1], elapsed)
        if val is not None and it % args.val_every == 0:
            reports.append(dict(iteration=it, **with_ema(lambda: evaluate(policy, val, train.stats))))
            print(f"\ntrain_policy.py: val at {it}: {json.dumps(reports[-1])}", file=sys.stderr, flush=True)
        if time.time() - last_save > 120:
            save()
            last_save = time.time()
    bar.close()
    if val is not None and (not reports or reports[-1]["iteration"] != it):
        reports.append(dict(iteration=it, **with_ema(lambda: evaluate(policy, val, train.stats))))
    save()
    curves.write_csv(os.path.join(args.out, "loss.csv"), rows)
    run = dict(args=vars(args), iterations=it, elapsed_s=round(elapsed, 1), frames=len(train),
               val=reports[-1] if reports else None, reports=reports)
    with open(os.path.join(args.out, "run.json"), "w") as f:
        json.dump(run, f, indent=2)
    print(f"train_policy.py: {it} iterations, {elapsed / 60:.1f} min; val {json.dumps(run['val'])}",
          file=sys.stderr)
    return 0


def export(args, cfg, tok):
    """<out>/state.pt's EMA weights -> a checkpoint directory (F16)."""
    from lamem_train.export import export as write, check_roundtrip
    st = torch.load(os.path.join(args.out, "state.pt"))
    model = build(cfg, None, args.seed)
    sd = dict(st["model"])
    sd.update(st["ema"])
    model.load_state_dict(sd, strict=False)
    # The memory modules are not part of this stage: the checkpoint holds what it trained.
    keep = {k: v for k, v in model.state_dict().items() if k.startswith(TRAINED)}

    class Only(torch.nn.Module):
        def state_dict(self, *a, **k):
            return keep
    note = args.note or (f"train_policy.py: {st['iteration']} iterations ({st['elapsed_s'] / 60:.0f} min) on "
                         f"{st['args']['data']}, {st['args']['representation']} actions, EMA {st['args']['ema']}")
    path = write(Only(), cfg, "", "policy", args.export, args.tokenizer, st["stats"], "F16", note,
                 dict(iterations=str(st["iteration"])))
    check_roundtrip(Only(), os.path.join(args.export, "model.safetensors"))
    if args.name:
        with open(path) as f:
            written = json.load(f)
        written["name"] = args.name
        with open(path, "w") as f:
            json.dump(written, f, indent=2)
    # The EMA weights as a stage the memory stage starts from (train.py --init <out>/stage.pt).
    torch.save(dict(model=keep, stats=st["stats"], config=cfg.raw, iteration=st["iteration"], args=st["args"]),
               os.path.join(args.out, "stage.pt"))
    print(f"train_policy.py: wrote {args.export} ({path})", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
