#!/usr/bin/python3
"""Stage 1: perception pretraining of the vision towers and the projector on
the renderer's true state (lamem_train/perception.py), batched, before the
end-to-end training of train.py (stage 2, --init <this run>/state.pt).

  /usr/bin/python3 training/pretrain.py --data data/tabletop --val data/val \\
      --minutes 20 --out runs/perception [--resume]

Why a separate stage: the end-to-end unroll (train.py) processes one step at
a time through ViTs, LLM, memory and DiT (about 10 samples/s here); the
towers alone, vectorised over a batch of random frames with functorch.vmap,
take about 100 samples/s, and random frames from all episodes decorrelate the
gradient that consecutive steps of two episodes do not. It stands in for the
pretrained DINOv2/SigLIP towers the paper's Prismatic backbone starts from.

Each iteration: --batch random steps (all episodes, intro included), X_t =
projector(ViTs(o_t)) for each, the readout regresses the 9 state targets from
X_t; AdamW on towers + projector + readout. Resumable (<out>/state.pt, same
settings); progress bar with loss and ETA; loss.csv and loss.png; with --val,
the held-out errors (fingertip cm, open/held accuracy, waypoint offset cm)
every --val-every iterations and at the end, in run.json.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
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
from lamem_train import curves, data, perception, run_dir  # noqa: E402
from lamem_train.build_model import build  # noqa: E402
from lamem_train.progress import Progress  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIXED = ("data", "config", "batch", "lr", "warmup", "weight_decay", "seed", "target")
PREFIXES = ("vision.", "projector.")  # what stage 2 takes over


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
    ap.add_argument("--target", default="state", choices=["state", "chunk"],
                    help="state: the 9 true-state targets (the pretraining); chunk: the first 8 rows of the "
                         "normalised action chunk (a probe: what the end-to-end loss asks the towers for)")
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


def scores(pred, target):
    if target.shape[1] == perception.STATE_DIM:
        return perception.report(pred, target)
    e = ((pred - target) ** 2).reshape(len(pred), CHUNK_ROWS, -1)
    return dict(mse=float(e.mean()), translation_mse=float(e[..., :3].mean()), gripper_mse=float(e[..., 6].mean()))


def main(argv=None):
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    state_path, state = run_dir.open_run(args, "pretrain.py", FIXED, {"target": "state"})
    try:
        cfg = load_config(args.config)
        train_eps = data.load_episodes(args.data, cfg.image_size)
        norm = data.Normalizer(data.statistics(train_eps, "pretrain")) if args.target == "chunk" else None
        images, target = frames(train_eps, args.data, args.target, norm)
        val = (frames(data.load_episodes(args.val, cfg.image_size), args.val, args.target, norm)
               if args.val else None)
    except (OSError, ValueError, KeyError, RuntimeError) as e:
        sys.exit(f"pretrain.py: {type(e).__name__}: {e}")
    model = build(cfg, None, args.seed)
    readout = perception.StateReadout(cfg.llm.hidden, out=target.shape[1])
    encode = vmap(lambda img: model.projector(torch.cat([v(img) for v in model.vision], -1)))
    params = list(model.vision.parameters()) + list(model.projector.parameters()) + list(readout.parameters())
    opt = torch.optim.AdamW(params, lr=args.lr, weight_decay=args.weight_decay)
    it, elapsed0, rows, reports = 0, 0.0, [], []
    if state:
        model.load_state_dict(state["model"], strict=False)
        readout.load_state_dict(state["readout"])
        opt.load_state_dict(state["opt"])
        it, elapsed0, rows, reports = state["iteration"], state["elapsed_s"], state["rows"], state["reports"]

    def evaluate():
        with torch.no_grad():
            pred = torch.cat([readout(encode(val[0][i:i + 64])) for i in range(0, len(val[0]), 64)])
        return scores(pred, val[1])

    def save():
        keep = {k: v for k, v in model.state_dict().items() if k.startswith(PREFIXES)}
        torch.save(dict(model=keep, readout=readout.state_dict(), opt=opt.state_dict(), iteration=it,
                        elapsed_s=elapsed, rows=rows, reports=reports, args=vars(args)), state_path + ".tmp")
        os.replace(state_path + ".tmp", state_path)

    print(f"pretrain.py: {len(images)} frames from {args.data}, batch {args.batch}, from iteration {it}",
          file=sys.stderr, flush=True)
    gen = torch.Generator().manual_seed(args.seed * 1000003 + it)
    bar = Progress(args.steps, args.minutes * 60, it, elapsed0)
    t0, elapsed, last_save = time.time(), elapsed0, time.time()
    while not ((args.steps and it >= args.steps) or (args.minutes and elapsed >= args.minutes * 60)):
        lr = args.lr * min(1.0, (it + 1) / args.warmup)
        for g in opt.param_groups:
            g["lr"] = lr
        idx = torch.randint(len(images), (args.batch,), generator=gen)
        loss = readout.loss(encode(images[idx]), target[idx])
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
                    title=f"stage 1: state-target MSE ({args.data})")
    constant = scores(target.mean(0).expand_as(val[1]), val[1]) if val is not None else None
    run = dict(args=vars(args), iterations=it, elapsed_s=round(elapsed, 1), frames=len(images),
               val=reports[-1] if reports else None, val_constant_predictor=constant)
    with open(os.path.join(args.out, "run.json"), "w") as f:
        json.dump(run, f, indent=2)
    print(f"pretrain.py: {it} iterations, {elapsed / 60:.1f} min; val {json.dumps(run['val'])}; "
          f"constant predictor {json.dumps(constant)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
