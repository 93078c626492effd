#!/usr/bin/python3
"""Trains the tiny LaMem-VLA end to end on a synthetic toy task, on CPU, and
exports a checkpoint directory the C++ engine loads.

Task ("toy reach"): a 112x112 image shows a coloured block on a grey table;
the instruction names its colour and a direction ("move the red block to the
left"). The expert moves the block 0.02 per step in that direction (action
dims 0, 1), holds the gripper closed for the first half of the 12-step
episode and open for the second half (dim 6) -- the image alone does not
show the time step, so the long-term memory (past action tokens) helps.

Loss: the diffusion objective of eq. 10, eps-MSE at a uniform random
timestep on the normalised 16x7 chunk; the condition is replaced by the
learned null condition 10% of the time (classifier-free guidance). The
memory modules are trained through the seeker and condensers at every step;
vault contents are detached (as stored at inference).

Usage: /usr/bin/python3 training/lab/train_tiny.py [--minutes 50] [--out tests/fixtures/tiny-toy]

Speed: Debian's torch calls the system libblas, which is the reference BLAS
unless an optimised one is selected; with libopenblas0-openmp installed
(apt-get install libopenblas0-openmp) this script re-executes itself with
that library first on LD_LIBRARY_PATH (without changing the system-wide
alternative) and with large malloc thresholds, about 10x faster. One torch
thread: two threads were slower on the shared 2-core machine.
"""

import argparse
import json
import math
import os
import random
import shutil
import sys
import time

import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # training/
from lamem_ref import memory as mem  # noqa: E402
from lamem_ref.action_expert import alphas_cumprod  # noqa: E402
from lamem_ref.config import load_config  # noqa: E402
from lamem_ref.model import LaMemVLA  # noqa: E402
from lamem_ref.safetensors_io import save_file  # noqa: E402
from lamem_ref.tokenizer import PromptTokenizer  # noqa: E402
from lamem_ref.vision import encode_image  # noqa: E402

OPENBLAS_DIR = "/usr/lib/x86_64-linux-gnu/openblas-openmp"


def reexec_with_fast_env():
    if os.environ.get("LAMEM_TRAIN_ENV") == "1":
        return
    env = dict(os.environ, LAMEM_TRAIN_ENV="1", MALLOC_TRIM_THRESHOLD_="1000000000",
               MALLOC_MMAP_THRESHOLD_="1000000000", MALLOC_TOP_PAD_="1000000000")
    if os.path.isdir(OPENBLAS_DIR):
        env["LD_LIBRARY_PATH"] = OPENBLAS_DIR + (":" + env["LD_LIBRARY_PATH"] if env.get("LD_LIBRARY_PATH") else "")
    else:
        print("note: libopenblas0-openmp not installed; torch uses the reference BLAS (slow)", flush=True)
    os.execve(sys.executable, [sys.executable] + sys.argv, env)


COLORS = {"red": (220, 40, 40), "green": (40, 180, 60), "blue": (40, 70, 220), "yellow": (230, 210, 40)}
DIRS = {"to the left": (-1, 0), "to the right": (1, 0), "up": (0, -1), "down": (0, 1)}
STEP, EPISODE, HORIZON = 0.02, 12, 16
# Normalisation (q01/q99) of the expert actions: dims 0-1 in [-STEP, STEP].
Q01 = [-STEP, -STEP, 0.0, 0.0, 0.0, 0.0, 0.0]
Q99 = [STEP, STEP, 0.0, 0.0, 0.0, 0.0, 1.0]
MASK = [True, True, True, True, True, True, False]


def render(size, color, pos):
    img = torch.full((size, size, 3), 128, dtype=torch.uint8)
    c = torch.tensor(color, dtype=torch.uint8)
    s = size // 8
    x, y = int(pos[0] * (size - s)), int(pos[1] * (size - s))
    img[y:y + s, x:x + s] = c
    return img


def expert_chunk(t, direction):
    """Normalised [-1, 1] chunk of the expert actions a_t .. a_{t+15}."""
    a = torch.zeros(HORIZON, 7)
    for k in range(HORIZON):
        a[k, 0], a[k, 1] = direction  # = STEP * d normalised to [-1, 1]
        a[k, 6] = 1.0 if (t + k) < EPISODE // 2 else -1.0  # gripper closed, then open
    return a


def memory_step(model, cfg, short, long_, x, instr):
    """Differentiable read: seeker + condensers over the (detached) vaults."""
    q_t = model.seeker(x, instr)
    q = mem.row_mean(q_t.detach())
    outs = []
    for use, vault, former in ((cfg.memory.use_short, short, "short"), (cfg.memory.use_long, long_, "long")):
        if not use:
            outs.append(None)
            continue
        idx, _, _ = mem.top_k(q, vault, cfg.memory.top_k)
        z = mem.evidence([vault.units[i] for i in idx], model.seeker.cfg, torch.zeros(0, cfg.llm.hidden))
        outs.append(getattr(model.condenser, former)(q_t, z))
    return outs


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="configs/tiny.json")
    ap.add_argument("--out", default="tests/fixtures/tiny-toy")
    ap.add_argument("--tokenizer", default="checkpoints/tiny-untrained/tokenizer.model")
    ap.add_argument("--minutes", type=float, default=50.0)
    ap.add_argument("--episodes", type=int, default=0, help="stop after this many episodes (0: time only)")
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--init", default="", help="checkpoint directory to continue training from")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    rng = random.Random(args.seed)
    cfg = load_config(args.config)
    model = LaMemVLA(cfg, with_memory=True)
    if args.init:
        from lamem_ref.safetensors_io import load_file
        model.load_state_dict(load_file(os.path.join(args.init, "model.safetensors")))
    tok = PromptTokenizer(args.tokenizer, cfg.llm.max_instruction_tokens)
    ab = torch.tensor(alphas_cumprod(cfg.action_expert.train_steps), dtype=torch.float32)
    opt = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=0.0)
    mc = model.curator.reduce.in_features if hasattr(model, "curator") else cfg.llm.hidden
    assert mc == cfg.llm.hidden
    t0, episodes, ema = time.time(), 0, None
    while time.time() - t0 < args.minutes * 60 and (args.episodes == 0 or episodes < args.episodes):
        color = rng.choice(list(COLORS))
        dname = rng.choice(list(DIRS))
        d = DIRS[dname]
        pos = [rng.uniform(0.3, 0.7), rng.uniform(0.3, 0.7)]
        ids = tok.encode(f"move the {color} block {dname}")
        short, long_ = mem.Vault(cfg.memory.capacity), mem.Vault(cfg.memory.capacity)
        opt.zero_grad()
        total = 0.0
        for t in range(EPISODE):
            img = render(cfg.image_size, COLORS[color], pos)
            x_t = encode_image(model.vision, model.projector, img)
            instr = model.llm.embed_tokens(torch.tensor(ids))
            m_s, m_l = memory_step(model, cfg, short, long_, x_t, instr)
            z = model.weaver(model.llm, ids, x_t, m_s, m_l)
            a0 = expert_chunk(t, d)
            n = rng.randrange(cfg.action_expert.train_steps)
            eps = torch.randn_like(a0)
            a_n = ab[n].sqrt() * a0 + (1 - ab[n]).sqrt() * eps
            cond = model.action_expert.z_embedder.uncondition if rng.random() < 0.1 else z
            loss = F.mse_loss(model.action_expert(a_n, n, cond), eps) / EPISODE
            loss.backward()
            total += loss.item()
            with torch.no_grad():  # write step t into the vaults (detached, as at inference)
                if cfg.memory.use_short:
                    short.append_mean_key(t, model.curator(x_t))
                if cfg.memory.use_long:
                    long_.append_mean_key(t, z)
            pos = [min(max(pos[0] + STEP * d[0], 0.0), 1.0), min(max(pos[1] + STEP * d[1], 0.0), 1.0)]
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        opt.step()
        episodes += 1
        ema = total if ema is None else 0.98 * ema + 0.02 * total
        if episodes % 20 == 0:
            print(f"episode {episodes} loss {ema:.4f} ({time.time() - t0:.0f} s)", flush=True)
    minutes = (time.time() - t0) / 60
    os.makedirs(args.out, exist_ok=True)
    raw = dict(cfg.raw)
    if not raw["name"].endswith("-toy"):
        raw["name"] = raw["name"] + "-toy"
    raw["note"] = (f"trained {minutes:.1f} min ({episodes} episodes, final loss {ema:.4f}) on the synthetic "
                   "toy-reach task of training/lab/train_tiny.py; not a real robot policy")
    with open(os.path.join(args.out, "config.json"), "w") as f:
        json.dump(raw, f, indent=2)
    save_file(model.state_dict(), os.path.join(args.out, "model.safetensors"), dtype="F16",
              metadata={"name": raw["name"], "episodes": episodes})
    shutil.copy(args.tokenizer, os.path.join(args.out, "tokenizer.model"))
    with open(os.path.join(args.out, "dataset_statistics.json"), "w") as f:
        json.dump({"toy_reach": {"action": {"q01": Q01, "q99": Q99, "mask": MASK}}}, f, indent=2)
    print(f"wrote {args.out}: {episodes} episodes in {minutes:.1f} min, loss {ema:.4f}")


if __name__ == "__main__":
    reexec_with_fast_env()
    main()
