#!/usr/bin/python3
"""Stage 1: perception pretraining of the vision towers and the projector on
the renderer's true state (lamem_train/perception.py), batched, before the
end-to-end training of train.py (stage 2, --init <this run>/state.pt).

  /usr/bin/python3 training/lab/pretrain.py --data data/tabletop --val data/val \\
      --minutes 20 --out runs/perception [--resume]

Why a separate stage: the end-to-end unroll (train.py) processes one step at
a time through ViTs, LLM, memory and DiT (about 10 samples/s here); the
towers alone, vectorised over a batch of random frames with functorch.vmap,
take about 100 samples/s, and random frames from all episodes decorrelate the
gradient that consecutive steps of two episodes do not. It stands in for the
pretrained DINOv2/SigLIP towers the paper's Prismatic backbone starts from.

Each iteration: --batch random steps (all episodes, intro included), X_t =
projector(ViTs(o_t)) for each, the readout regresses the 9 state targets from
X_t; AdamW on towers + projector + readout.

--target vlm (stage 1b, "grounding"): also Z_action = LLaMA([BOS; X_t; I;
Q_action])[-N_a:] (the weaver without memory tokens, eq. 9), and a second
readout regresses the same 9 targets from Z_action, so the LLM learns to
read where the expert is heading from the frame and the instruction (which
block, which bowl) -- what the towers alone cannot know. A batch holds
frames whose prompts have the same length (vmap needs equal shapes);
towers, projector, LLM, weaver and both readouts are trained; --init starts
from a --target state or vlm run.

--relational-weight (stage 1c, with --target vlm and --dense-weight): the
relational terms of lamem_train/relational.py, so Z_action says where the
goal is relative to the fingertip, not only which object it is.
--diffusion-weight: the action expert trained on the frame's normalised
chunk (eq. 10, --repeats draws, a shared timestep per draw across the
batch; the null condition with --p-uncond), batched per frame instead of
the unrolled windows of stage 2; train.py --init then takes the action
expert over too. Resumable (<out>/state.pt, same
settings); progress bar with loss and ETA; loss.csv and loss.png; with --val,
the held-out errors (fingertip cm, open/held accuracy, waypoint offset cm)
every --val-every iterations and at the end, in run.json.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # training/
from lamem_train import runtime_env  # noqa: E402

if __name__ == "__main__":
    runtime_env.ensure()

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import torch  # noqa: E402
from functorch import vmap  # noqa: E402  (torch 1.13: torch.func does not exist yet)

from lamem_ref.config import load_config  # noqa: E402
from lamem_ref.tokenizer import PromptTokenizer  # noqa: E402
from lamem_ref.action_expert import alphas_cumprod  # noqa: E402
from lamem_train import curves, data, perception, relational, run_dir  # noqa: E402
from lamem_train.build_model import build  # noqa: E402
from lamem_train.progress import Progress  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FIXED = ("data", "config", "batch", "lr", "warmup", "weight_decay", "seed", "target", "init", "dense_weight",
         "relational_weight", "diffusion_weight", "repeats", "p_uncond")
OPTIONAL = {"target": "state", "init": "", "dense_weight": 0.0, "relational_weight": 0.0, "diffusion_weight": 0.0,
            "repeats": 4, "p_uncond": 0.1}  # absent from states of older runs
PREFIXES = ("vision.", "projector.")  # what stage 2 takes over
VLM_PREFIXES = PREFIXES + ("llm.", "weaver.")  # and with --target vlm


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="demonstrations recorded with Step.state (docs/DATA.md)")
    ap.add_argument("--val", default="", help="held-out demonstrations for the error report")
    ap.add_argument("--out", required=True)
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--steps", type=int, default=0)
    ap.add_argument("--minutes", type=float, default=0.0)
    ap.add_argument("--config", default=os.path.join(ROOT, "configs/tiny.json"))
    ap.add_argument("--target", default="state", choices=["state", "chunk", "vlm"],
                    help="state: the 9 true-state targets (the pretraining); chunk: the first 8 rows of the "
                         "normalised action chunk (a probe: what the end-to-end loss asks the towers for); "
                         "vlm: the state targets from X_t and from Z_action (stage 1b)")
    ap.add_argument("--init", default="", help="a --target state or vlm run's state.pt to start from")
    ap.add_argument("--dense-weight", type=float, default=0.0,
                    help="weight of the dense per-patch targets (perception.patch_targets: what object is in "
                         "each patch of X_t, where the fingertip is) and, with --target vlm, of the goal pointer "
                         "from Z_action; needs demos with Step.objects (0 = off)")
    ap.add_argument("--relational-weight", type=float, default=0.0,
                    help="with --target vlm and --dense-weight: weight of the relational terms (lamem_train/"
                         "relational.py: X_t positions, two LLM heads on the goal and fingertip patches, the "
                         "goal-minus-fingertip pixels from Z_action; 0 = off)")
    ap.add_argument("--diffusion-weight", type=float, default=0.0,
                    help="with --target vlm: weight of the action expert's diffusion loss on each frame's chunk "
                         "(0 = off: the action expert is not trained)")
    ap.add_argument("--repeats", type=int, default=4, help="diffusion draws per frame (CogACT)")
    ap.add_argument("--p-uncond", type=float, default=0.1, help="probability of the null condition (CFG)")
    ap.add_argument("--tokenizer", default=os.path.join(ROOT, "checkpoints/tiny-untrained/tokenizer.model"))
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--warmup", type=int, default=50)
    ap.add_argument("--weight-decay", type=float, default=0.01)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--val-every", type=int, default=250)
    args = ap.parse_args(argv)
    if args.steps <= 0 and args.minutes <= 0:
        ap.error("give a budget: --steps and/or --minutes")
    if args.batch < 1:
        ap.error("--batch must be >= 1")
    if args.relational_weight > 0 and (args.target != "vlm" or args.dense_weight <= 0):
        ap.error("--relational-weight needs --target vlm and --dense-weight")
    if args.diffusion_weight > 0 and args.target != "vlm":
        ap.error("--diffusion-weight needs --target vlm")
    return args


CHUNK_ROWS = 8


def frames(episodes, what, target, norm):
    """All steps -> (images [N,S,S,3], targets [N,9] (state) or [N,56] (chunk rows 0-7, normalised))."""
    images = torch.cat([e.images for e in episodes])
    if target == "chunk":
        return images, torch.cat([norm(e.chunks)[:, :CHUNK_ROWS].reshape(len(e), -1) for e in episodes])
    if not all(e.states is not None for e in episodes):
        raise ValueError(f"{what}: some episodes have no Step.state: re-record them with this lamem-record")
    return images, perception.targets(torch.cat([e.states for e in episodes]))


def dense_frames(episodes, what, cfg):
    """Per-frame patch_targets of all steps (perception.py)."""
    if not all(e.objects is not None for e in episodes):
        raise ValueError(f"{what}: some episodes have no Step.objects: re-record them with this lamem-record")
    grid = cfg.image_size // cfg.vision[0].patch
    per = [perception.patch_targets(e.objects, e.pixels, cfg.image_size, grid, e.states) for e in episodes]
    return {k: torch.cat([d[k] for d in per]) for k in per[0]}


def uv_frames(episodes, cfg):
    """Per-frame relational.uv_targets of all steps."""
    return torch.cat([relational.uv_targets(e.objects, e.pixels, e.states, cfg.image_size) for e in episodes])


def prompt_groups(episodes, tok):
    """Frames grouped by prompt length: {L: (frame indices [n], ids [n, L])}."""
    by_len = {}
    base = 0
    for e in episodes:
        ids = tok.encode(e.instruction)
        by_len.setdefault(len(ids), []).append((torch.arange(base, base + len(e)), ids))
        base += len(e)
    return {n: (torch.cat([f for f, _ in g]),
                torch.cat([torch.tensor(ids, dtype=torch.long).expand(len(f), -1) for f, ids in g]))
            for n, g in sorted(by_len.items())}


def scores(pred, target):
    if target.shape[1] == perception.STATE_DIM:
        return perception.report(pred, target)
    e = ((pred - target) ** 2).reshape(len(pred), CHUNK_ROWS, -1)
    return dict(mse=float(e.mean()), translation_mse=float(e[..., :3].mean()), gripper_mse=float(e[..., 6].mean()))


def main(argv=None):
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    state_path, state = run_dir.open_run(args, "pretrain.py", FIXED, OPTIONAL)
    vlm = args.target == "vlm"
    try:
        cfg = load_config(args.config)
        train_eps = data.load_episodes(args.data, cfg.image_size)
        norm = data.Normalizer(data.statistics(train_eps, "pretrain")) if args.target == "chunk" else None
        images, target = frames(train_eps, args.data, args.target, norm)
        val_eps = data.load_episodes(args.val, cfg.image_size) if args.val else None
        val = frames(val_eps, args.val, args.target, norm) if args.val else None
        tok = PromptTokenizer(args.tokenizer, cfg.llm.max_instruction_tokens) if vlm else None
        groups = prompt_groups(train_eps, tok) if vlm else None
        val_groups = prompt_groups(val_eps, tok) if vlm and args.val else None
        dense = dense_frames(train_eps, args.data, cfg) if args.dense_weight > 0 else None
        val_dense = dense_frames(val_eps, args.val, cfg) if args.dense_weight > 0 and args.val else None
        if args.relational_weight > 0:
            dense["uv"] = uv_frames(train_eps, cfg)
            if val_dense is not None:
                val_dense["uv"] = uv_frames(val_eps, cfg)
        diffusion = args.diffusion_weight > 0
        if diffusion:
            stats = data.default_statistics(args.data, train_eps)  # what train.py normalises with
            chunk_norm = data.Normalizer(stats)
            chunks = torch.cat([chunk_norm(e.chunks) for e in train_eps])
            val_chunks = torch.cat([chunk_norm(e.chunks) for e in val_eps]) if args.val else None
        init = None
        if args.init and not state:
            try:
                init = torch.load(args.init)
            except Exception as e:  # a truncated or foreign file
                raise ValueError(f"--init {args.init}: cannot read: {e}") from e
            if not isinstance(init, dict) or init.get("args", {}).get("target", "state") not in ("state", "vlm"):
                raise ValueError(f"--init {args.init}: not a pretrain.py --target state or vlm run")
    except (OSError, ValueError, KeyError, RuntimeError) as e:
        sys.exit(f"pretrain.py: {type(e).__name__}: {e}")
    model = build(cfg, None, args.seed)
    readout = perception.StateReadout(cfg.llm.hidden, out=target.shape[1])
    readout_z = perception.StateReadout(cfg.llm.hidden) if vlm else None
    patches = perception.PatchReadout(cfg.llm.hidden) if dense is not None else None
    pointer = perception.GoalPointer(cfg.llm.hidden) if dense is not None and vlm else None
    grid = cfg.image_size // cfg.vision[0].patch
    rel = relational.Relational(cfg.llm.hidden, cfg.llm.n_action_queries, grid) if args.relational_weight > 0 else None
    extra = [m for m in (patches, pointer, rel) if m is not None]
    abar = torch.tensor(alphas_cumprod(cfg.action_expert.train_steps), dtype=torch.float32)
    cell_px = cfg.vision[0].patch * 1.0
    towers = lambda img: model.projector(torch.cat([v(img) for v in model.vision], -1))
    encode = vmap(towers)

    def x_and_z(img, ids):
        """(X_t, Z_action, the last LLM layer's attention rows of the action
        queries [heads, N_a, T]) of one frame: the weaver without memory
        tokens (eq. 9)."""
        x = towers(img)
        probs = []
        z = model.weaver(model.llm, ids, x, probs=probs)
        return x, z, probs[0][:, -z.shape[0]:]
    encode_vlm = vmap(x_and_z)  # over a batch of frames whose prompts have one length
    params = list(model.vision.parameters()) + list(model.projector.parameters()) + list(readout.parameters())
    if vlm:
        params += list(model.llm.parameters()) + list(model.weaver.parameters()) + list(readout_z.parameters())
    if diffusion:
        params += list(model.action_expert.parameters())
    for m in extra:
        params += list(m.parameters())
    opt = torch.optim.AdamW(params, lr=args.lr, weight_decay=args.weight_decay)
    it, elapsed0, rows, reports = 0, 0.0, [], []
    if init is not None:
        model.load_state_dict(init["model"], strict=False)
        readout.load_state_dict(init["readout"])
        for head, name in ((patches, "patches"), (readout_z, "readout_z"), (pointer, "pointer"), (rel, "relational")):
            if head is not None and init.get(name) is not None:
                head.load_state_dict(init[name])
    if state:
        model.load_state_dict(state["model"], strict=False)
        readout.load_state_dict(state["readout"])
        if vlm:
            readout_z.load_state_dict(state["readout_z"])
        if patches is not None:
            patches.load_state_dict(state["patches"])
        if pointer is not None:
            pointer.load_state_dict(state["pointer"])
        if rel is not None:
            rel.load_state_dict(state["relational"])
        opt.load_state_dict(state["opt"])
        it, elapsed0, rows, reports = state["iteration"], state["elapsed_s"], state["rows"], state["reports"]

    def evaluate():
        with torch.no_grad():
            if not vlm:
                xs = torch.cat([encode(val[0][i:i + 64]) for i in range(0, len(val[0]), 64)])
                out = scores(readout(xs), val[1])
                if patches is not None:
                    out.update(perception.patch_report(xs, val_dense, patches, cell_px))
                return out
            xs, zs, attns = [None] * len(val[0]), [None] * len(val[0]), [None] * len(val[0])
            for frames_g, ids_g in val_groups.values():
                for i in range(0, len(frames_g), 64):
                    f = frames_g[i:i + 64]
                    x, z, a = encode_vlm(val[0][f], ids_g[i:i + 64])
                    for j, k in enumerate(f.tolist()):
                        xs[k], zs[k], attns[k] = x[j], z[j], a[j, :, :, :1 + x.shape[1]]  # BOS and X_t columns
            xs, zs, attns = torch.stack(xs), torch.stack(zs), torch.stack(attns)
            out = dict(x_t=scores(readout(xs), val[1]), z_action=scores(readout_z(zs), val[1]))
            if patches is not None:
                out["patches"] = perception.patch_report(xs, val_dense, patches, cell_px, zs, pointer)
            if rel is not None:
                out["relational"] = relational.report(xs, zs, attns, 1, val_dense["uv"], val_dense["goal"],
                                                      val_dense["tip"], rel, cfg.image_size)
            if diffusion:
                out["diffusion"] = diffusion_report(zs)
            return out

    def dit_batch(a_n, t, z):
        """The DiT on a batch with one timestep t: eps [B, H, 7]."""
        return vmap(lambda a, c: model.action_expert(a, t, c))(a_n, z)

    def diffusion_loss(a0, z, g):
        """Eq. 10 on a batch of frames: R draws, each with one timestep for
        the batch and per-frame noise; the null condition with p_uncond."""
        total = 0.0
        for _ in range(args.repeats):
            n = int(torch.randint(abar.shape[0], (1,), generator=g))
            eps = torch.randn(a0.shape, generator=g)
            a_n = abar[n].sqrt() * a0 + (1 - abar[n]).sqrt() * eps
            null = (torch.rand(a0.shape[0], generator=g) < args.p_uncond)[:, None, None]
            c = torch.where(null, model.action_expert.z_embedder.uncondition.expand_as(z), z)
            total = total + torch.mean((dit_batch(a_n, n, c) - eps) ** 2)
        return total / args.repeats

    def diffusion_report(zs):
        """Held-out eps-MSE with the frame's own Z_action, a shuffled one and the null condition (same draws)."""
        g = torch.Generator().manual_seed(12345)
        perm = torch.randperm(len(zs), generator=g)
        out = {}
        for name, c in (("true", zs), ("shuffled", zs[perm]),
                        ("null", model.action_expert.z_embedder.uncondition.expand_as(zs))):
            g.manual_seed(777)
            tot = 0.0
            for _ in range(4):
                n = int(torch.randint(abar.shape[0], (1,), generator=g))
                eps = torch.randn(val_chunks.shape, generator=g)
                a_n = abar[n].sqrt() * val_chunks + (1 - abar[n]).sqrt() * eps
                tot += float(torch.cat([(dit_batch(a_n[i:i + 128], n, c[i:i + 128]) - eps[i:i + 128]) ** 2
                                        for i in range(0, len(zs), 128)]).mean())
            out[f"eps_mse_{name}"] = tot / 4
        return out

    def save():
        prefixes = (VLM_PREFIXES + (("action_expert.",) if diffusion else ())) if vlm else PREFIXES
        keep = {k: v for k, v in model.state_dict().items() if k.startswith(prefixes)}
        torch.save(dict(model=keep, readout=readout.state_dict(),
                        readout_z=readout_z.state_dict() if vlm else None,
                        patches=patches.state_dict() if patches is not None else None,
                        pointer=pointer.state_dict() if pointer is not None else None,
                        relational=rel.state_dict() if rel is not None else None,
                        stats=stats if diffusion else None, opt=opt.state_dict(), iteration=it,
                        elapsed_s=elapsed, rows=rows, reports=reports, args=vars(args)), state_path + ".tmp")
        os.replace(state_path + ".tmp", state_path)

    def batch_loss():
        if not vlm:
            idx = torch.randint(len(images), (args.batch,), generator=gen)
            x = encode(images[idx])
            loss = readout.loss(x, target[idx])
            if patches is not None:
                loss = loss + args.dense_weight * patches.loss(x, {k: v[idx] for k, v in dense.items()})
            return loss
        sizes = torch.tensor([len(f) for f, _ in groups.values()], dtype=torch.float)
        frames_g, ids_g = list(groups.values())[int(torch.multinomial(sizes, 1, generator=gen))]
        pick = torch.randint(len(frames_g), (args.batch,), generator=gen)
        idx = frames_g[pick]
        x, z, attn = encode_vlm(images[idx], ids_g[pick])
        loss = readout.loss(x, target[idx]) + readout_z.loss(z, target[idx])
        if patches is not None:
            tg = {k: v[idx] for k, v in dense.items()}
            loss = loss + args.dense_weight * (patches.loss(x, tg) + pointer.loss(z, x, tg["goal"]))
            if rel is not None:  # X_t starts after BOS (no memory tokens here)
                loss = loss + args.relational_weight * rel.loss(x, z, attn, 1, tg["uv"], tg["goal"], tg["tip"])
        if diffusion:
            loss = loss + args.diffusion_weight * diffusion_loss(chunks[idx], z, gen)
        return loss

    print(f"pretrain.py: {len(images)} frames from {args.data}, batch {args.batch}, from iteration {it}",
          file=sys.stderr, flush=True)
    gen = torch.Generator().manual_seed(args.seed * 1000003 + it)
    bar = Progress(args.steps, args.minutes * 60, it, elapsed0)
    t0, elapsed, last_save = time.time(), elapsed0, time.time()
    while not ((args.steps and it >= args.steps) or (args.minutes and elapsed >= args.minutes * 60)):
        lr = args.lr * min(1.0, (it + 1) / args.warmup)
        for g in opt.param_groups:
            g["lr"] = lr
        loss = batch_loss()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, 1.0)
        opt.step()
        it += 1
        elapsed = elapsed0 + time.time() - t0
        if not math.isfinite(float(loss)):
            sys.exit(f"pretrain.py: loss is {float(loss)} at iteration {it}")
        rows.append((it, round(elapsed, 2), float(loss), args.batch, lr))
        bar.update(it, curves.ema([r[2] for r in rows[-200:]])[-1], elapsed)
        if val is not None and it % args.val_every == 0:
            reports.append(dict(iteration=it, **evaluate()))
            print(f"pretrain.py: val at {it}: {json.dumps(reports[-1])}", file=sys.stderr, flush=True)
        if time.time() - last_save > 120:
            save()
            last_save = time.time()
    bar.close()
    if val is not None and (not reports or reports[-1]["iteration"] != it):
        reports.append(dict(iteration=it, **evaluate()))
    save()
    curves.write_csv(os.path.join(args.out, "loss.csv"), rows)
    if rows:
        curves.plot([("perception", rows)], os.path.join(args.out, "loss.png"),
                    title=f"stage 1{'b' if vlm else ''}: " +
                          ("state MSE + per-patch" + (" + pointer" if vlm else "") + " losses" if dense is not None
                           else "state-target MSE") + f" ({args.data})")
    constant = scores(target.mean(0).expand_as(val[1]), val[1]) if val is not None else None
    if vlm and constant is not None:
        constant = dict(x_t=constant, z_action=constant)
    if constant is not None and dense is not None:  # the most frequent training patch, always
        mode = lambda v: int(torch.bincount(v).argmax())
        base = dict(tip_patch_acc=float((val_dense["tip"] == mode(dense["tip"])).float().mean()),
                    goal_patch_acc=float((val_dense["goal"] == mode(dense["goal"])).float().mean()),
                    empty_patch_acc=1.0, patch_class_acc=0.0)
        (constant.setdefault("patches", {}) if vlm else constant).update(base)
    run = dict(args=vars(args), iterations=it, elapsed_s=round(elapsed, 1), frames=len(images),
               val=reports[-1] if reports else None, val_constant_predictor=constant)
    with open(os.path.join(args.out, "run.json"), "w") as f:
        json.dump(run, f, indent=2)
    print(f"pretrain.py: {it} iterations, {elapsed / 60:.1f} min; val {json.dumps(run['val'])}; "
          f"constant predictor {json.dumps(constant)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
