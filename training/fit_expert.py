#!/usr/bin/python3
"""Fits a checkpoint's action expert alone on that checkpoint's own
conditions, with EMA weights (the last stages of training/recipes/tiny_tabletop.sh):

  /usr/bin/python3 training/fit_expert.py --checkpoint runs/e0 \\
      --data data/plain:200,data/settle --out runs/e1 --steps 3000 [--resume]

Why: a memory stage (train.py) trains the DiT on a few hundred windows,
and its control falls when the DiT trains there (training/notebook/
memory-stage-runs.md, runs 16-17); the per-frame stage
(train_policy.py --train-only action_expert) trains it on 10^5 frames with
an EMA but on memory-free conditions. Here Z_action is what the checkpoint
itself gives at each step of each episode, the vaults filled from step 0 as
at inference (policy_step.step, no gradient, the checkpoint's F16 weights);
the DiT then trains on those cached conditions as train_policy.py does
(a timestep per sample, warmup and cosine, EMA).

Writes <out>/features/*.pt (the cached conditions, one file per data source,
with a fingerprint of the weights they depend on: a resumed run, or a run of
a checkpoint this script wrote from the same input, reuses them;
--features-only computes them and exits, so sources can be computed side by
side), <out>/state.pt (resumable with the same settings), run.json and
<out>/checkpoint/: the input checkpoint with the action_expert.* tensors
replaced by the EMA weights, in the input's dtype.
Only non-intro steps are trained on (train_policy.py's Frames).
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # training/
from lamem_train import runtime_env  # noqa: E402

if __name__ == "__main__":
    runtime_env.ensure()

import argparse  # noqa: E402
import hashlib  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import shutil  # noqa: E402
import struct  # noqa: E402
import time  # noqa: E402

import torch  # noqa: E402

from lamem_ref.action_expert import alphas_cumprod  # noqa: E402
from lamem_ref.config import action_representation, load_config, state_dim  # noqa: E402
from lamem_ref.model import LaMemVLA  # noqa: E402
from lamem_ref.safetensors_io import load_file, save_file  # noqa: E402
from lamem_ref.tokenizer import PromptTokenizer  # noqa: E402
from lamem_train import action_space, data, demos  # noqa: E402
from lamem_train.ema import WeightAverage  # noqa: E402
from lamem_train.grad_vault import GradVault  # noqa: E402
from lamem_train.policy_step import step  # noqa: E402
from lamem_train.progress import Progress  # noqa: E402
from lamem_train.variants import raw_memory  # noqa: E402
from train_policy import dit_eps, lr_at, timestep_embedding  # noqa: E402

from functorch import vmap  # noqa: E402  (torch 1.13)


def load_checkpoint(path):
    cfg = load_config(os.path.join(path, "config.json"))
    model = LaMemVLA(cfg, with_memory=cfg.memory.use_short or cfg.memory.use_long)
    weights = load_file(os.path.join(path, "model.safetensors"))
    missing, unexpected = model.load_state_dict({k: v.float() for k, v in weights.items()}, strict=False)
    memory_off = not (cfg.memory.use_short or cfg.memory.use_long)
    unused = ("curator.", "seeker.", "condenser.") if memory_off else ("condenser.",) if raw_memory(cfg) else ()
    needed = [k for k in missing if not k.startswith(unused)]
    if needed or unexpected:
        raise ValueError(f"{path}: weights do not match its config: missing {needed[:3]}, unexpected {unexpected[:3]}")
    with open(os.path.join(path, "dataset_statistics.json")) as f:
        stats = json.load(f)
    return cfg, model.eval(), stats, conditions_fingerprint(weights, stats)


def conditions_fingerprint(weights, stats):
    """What the cached conditions depend on: every tensor but the action expert's, and the statistics (the
    state's normalisation). A checkpoint this script wrote has its input's, so its features are reused."""
    h = hashlib.sha1(json.dumps(stats, sort_keys=True).encode())
    for k in sorted(weights):
        if not k.startswith("action_expert."):
            h.update(k.encode())
            h.update(weights[k].numpy().tobytes())
    return h.hexdigest()


def feature_path(folder, src, per_task):
    """<folder>/<source, sanitised>[.per<N>].pt: one file per data source, so that several
    --features-only processes can fill one directory side by side."""
    name = "".join(ch if ch.isalnum() else "_" for ch in os.path.normpath(src).strip("/"))
    os.makedirs(folder, exist_ok=True)
    return os.path.join(folder, name + (f".per{per_task}" if per_task else "") + ".pt")


def weights_dtype(path):
    """The one dtype of a safetensors file's tensors (load_file gives float32)."""
    with open(path, "rb") as f:
        (n,) = struct.unpack("<Q", f.read(8))
        h = json.loads(f.read(n))
    kinds = {e["dtype"] for k, e in h.items() if k != "__metadata__"}
    if len(kinds) != 1:
        raise ValueError(f"{path} mixes dtypes {sorted(kinds)}")
    return kinds.pop()


@torch.no_grad()
def source_features(model, cfg, stats, tok, path, per_task=0):
    """Every non-intro step of every episode of `path`: (Z_action [N, N_a, C], normalised chunks [N, H, 7])."""
    norm, snorm = data.Normalizer(stats), action_space.StateNormalizer(stats) if state_dim(cfg) else None
    rep = action_representation(cfg)
    zs, chunks, n_eps, taken = [], [], 0, {}
    t0 = time.time()
    for f in data._recorded_files(path):
        for rec in demos.read_episodes(f):
            if per_task and taken.get(rec["task"], 0) >= per_task:
                continue
            taken[rec["task"]] = taken.get(rec["task"], 0) + 1
            ep = data.from_record(rec)
            ep.images = data.resize_images(ep.images, cfg.image_size)
            qs = action_space.observation_states(ep)
            target = norm(action_space.convert_chunks(ep.chunks, qs[:, :3], rep))
            ids = tok.encode(ep.instruction)
            short, long_ = GradVault(cfg.memory.capacity), GradVault(cfg.memory.capacity)
            for t in range(len(ep)):
                z, extra = step(model, cfg, None, short, long_, t, ep.images[t], ids,
                                state=snorm(qs[t]) if snorm else None)
                if extra is not None:
                    raise ValueError("a Table-4 consumer (extra DiT tokens): not supported here")
                if not bool(ep.in_intro[t]):
                    zs.append(z.clone())
                    chunks.append(target[t])
            n_eps += 1
            if n_eps % 50 == 0:
                print(f"fit_expert.py: {path}: {n_eps} episodes, {len(zs)} steps, {time.time() - t0:.0f} s",
                      file=sys.stderr, flush=True)
    return torch.stack(zs), torch.stack(chunks), n_eps


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", required=True, help="checkpoint directory whose conditions and DiT are used")
    ap.add_argument("--data", required=True, help="comma-separated demonstration files or directories, each "
                    "optionally with :N, the first N episodes of each of its tasks (else --per-task)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--features", default="", help="directory of cached conditions (default <out>/features)")
    ap.add_argument("--per-task", type=int, default=0, help="the first N episodes of each task of each source (0: all)")
    ap.add_argument("--features-only", action="store_true",
                    help="compute and cache the conditions of --data, then exit (run several side by side)")
    ap.add_argument("--steps", type=int, default=3000, help="stop after this many iterations (0: no limit)")
    ap.add_argument("--minutes", type=float, default=0.0, help="or after this much training time (0: no limit)")
    ap.add_argument("--batch", type=int, default=32, help="steps (cached conditions) per iteration")
    ap.add_argument("--repeats", type=int, default=4, help="diffusion draws per step, each its own timestep")
    ap.add_argument("--lr", type=float, default=1e-4, help="peak learning rate (AdamW)")
    ap.add_argument("--warmup", type=int, default=20, help="linear warmup iterations")
    ap.add_argument("--schedule-steps", type=int, default=0,
                    help="cosine decay to 10%% over this many iterations (0: over the budget)")
    ap.add_argument("--weight-decay", type=float, default=0.01)
    ap.add_argument("--ema", type=float, default=0.999, help="EMA decay; the export holds the average (0: live)")
    ap.add_argument("--p-uncond", type=float, default=0.1, help="probability of the null condition (CFG)")
    ap.add_argument("--seed", type=int, default=0, help="iteration i draws from (seed, i) only")
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    os.makedirs(args.out, exist_ok=True)
    state_path = os.path.join(args.out, "state.pt")
    if os.path.exists(state_path) and not args.resume:
        sys.exit(f"fit_expert.py: {state_path} exists: pass --resume or use a new --out")
    try:
        cfg, model, stats, fingerprint = load_checkpoint(args.checkpoint)
        tok = PromptTokenizer(os.path.join(args.checkpoint, "tokenizer.model"), cfg.llm.max_instruction_tokens)
        feats = {}
        for src in args.data.split(","):
            src, _, n_task = src.partition(":")
            per_task = int(n_task) if n_task else args.per_task
            path = feature_path(args.features or os.path.join(args.out, "features"), src, per_task)
            if not os.path.exists(path):
                z, c, n = source_features(model, cfg, stats, tok, src, per_task)
                torch.save(dict(z=z.half(), chunks=c, episodes=n, checkpoint=args.checkpoint,
                                fingerprint=fingerprint), path + ".tmp")
                os.replace(path + ".tmp", path)
            feats[path] = torch.load(path)
            if feats[path].get("fingerprint", fingerprint) != fingerprint or (
                    "fingerprint" not in feats[path] and feats[path]["checkpoint"] != args.checkpoint):
                raise ValueError(f"{path}: conditions of {feats[path]['checkpoint']}, whose weights outside the "
                                 f"action expert differ from {args.checkpoint}'s")
            print(f"fit_expert.py: {src}: {feats[path]['episodes']} episodes, {len(feats[path]['z'])} steps",
                  file=sys.stderr, flush=True)
        if args.features_only:
            return 0
    except (OSError, ValueError, KeyError, RuntimeError) as e:
        sys.exit(f"fit_expert.py: {type(e).__name__}: {e}")
    Z = torch.cat([f["z"] for f in feats.values()]).float()
    A = torch.cat([f["chunks"] for f in feats.values()])
    dit = model.action_expert
    model.requires_grad_(False)
    dit.requires_grad_(True)
    params = list(dit.parameters())
    ema = WeightAverage(dit, args.ema) if args.ema else None
    opt = torch.optim.AdamW(params, lr=args.lr, weight_decay=args.weight_decay)
    it, elapsed0, rows = 0, 0.0, []
    if args.resume and os.path.exists(state_path):
        st = torch.load(state_path)
        for k in ("checkpoint", "data", "per_task", "batch", "repeats", "lr", "warmup", "schedule_steps",
                  "weight_decay", "ema", "p_uncond", "seed"):
            if st["args"].get(k) != getattr(args, k):
                sys.exit(f"fit_expert.py: --resume: {k} was {st['args'].get(k)!r}, now {getattr(args, k)!r}")
        dit.load_state_dict(st["dit"])
        if ema is not None:
            ema.load(st["ema"])
        opt.load_state_dict(st["opt"])
        it, elapsed0, rows = st["iteration"], st["elapsed_s"], st["rows"]
    abar = torch.tensor(alphas_cumprod(cfg.action_expert.train_steps), dtype=torch.float32)

    def save():
        torch.save(dict(dit=dit.state_dict(), ema=ema.state() if ema else None, opt=opt.state_dict(), iteration=it,
                        elapsed_s=elapsed, rows=rows, args=vars(args)), state_path + ".tmp")
        os.replace(state_path + ".tmp", state_path)

    print(f"fit_expert.py: {len(Z)} steps, DiT {sum(p.numel() for p in params)} parameters, from iteration {it}",
          file=sys.stderr, flush=True)
    gen = torch.Generator()
    bar = Progress(args.steps, args.minutes * 60, it, elapsed0)
    t0, elapsed, last_save = time.time(), elapsed0, time.time()
    while not ((args.steps and it >= args.steps) or (args.minutes and elapsed >= args.minutes * 60)):
        gen.manual_seed(args.seed * 1000003 + it)
        lr = lr_at(args, it, elapsed)
        for g in opt.param_groups:
            g["lr"] = lr
        idx = torch.randint(len(Z), (args.batch,), generator=gen).repeat(args.repeats)
        a0, zz = A[idx], Z[idx]
        t = torch.randint(abar.shape[0], (len(idx),), generator=gen)
        eps = torch.randn(a0.shape, generator=gen)
        ab = abar[t][:, None, None]
        a_n = ab.sqrt() * a0 + (1 - ab).sqrt() * eps
        null = (torch.rand(len(idx), generator=gen) < args.p_uncond)[:, None, None]
        c = torch.where(null, dit.z_embedder.uncondition.expand_as(zz), zz)
        pred = vmap(lambda a, e, cc: dit_eps(dit, a, e, cc))(a_n, timestep_embedding(t), c)
        loss = torch.mean((pred - eps) ** 2)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, 1.0)
        opt.step()
        it += 1
        if ema is not None:
            ema.update(it)  # after the count, as train_policy.py's: the committed checkpoint's schedule
        elapsed = elapsed0 + time.time() - t0
        if not math.isfinite(float(loss)):
            sys.exit(f"fit_expert.py: loss is {float(loss)} at iteration {it}")
        rows.append((it, round(elapsed, 2), float(loss), lr))
        bar.update(it, sum(r[2] for r in rows[-200:]) / len(rows[-200:]), elapsed)
        if time.time() - last_save > 120:
            save()
            last_save = time.time()
    bar.close()
    save()
    # The checkpoint with its action expert replaced by the EMA weights, in the checkpoint's dtype.
    ckpt = os.path.join(args.out, "checkpoint")
    os.makedirs(ckpt, exist_ok=True)
    for name in ("config.json", "dataset_statistics.json", "tokenizer.model"):
        shutil.copyfile(os.path.join(args.checkpoint, name), os.path.join(ckpt, name))
    weights = load_file(os.path.join(args.checkpoint, "model.safetensors"))
    dtype = weights_dtype(os.path.join(args.checkpoint, "model.safetensors"))
    final = ema.state() if ema is not None else {n: p.detach().clone() for n, p in dit.named_parameters()}
    for n, e in final.items():
        key = "action_expert." + n
        if key not in weights or weights[key].shape != e.shape:
            sys.exit(f"fit_expert.py: {key}: not in {args.checkpoint} with shape {list(e.shape)}")
        weights[key] = e.clone()
    save_file(weights, os.path.join(ckpt, "model.safetensors"), dtype,
              dict(fitted=f"action_expert by fit_expert.py: {it} iterations on {args.data}, EMA {args.ema}"))
    with open(os.path.join(args.out, "run.json"), "w") as f:
        json.dump(dict(args=vars(args), iterations=it, elapsed_s=round(elapsed, 1), steps=len(Z),
                       final_loss=sum(r[2] for r in rows[-200:]) / max(1, len(rows[-200:]))), f, indent=2)
    print(f"fit_expert.py: {it} iterations, {elapsed / 60:.1f} min; wrote {ckpt}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
