#!/usr/bin/python3
"""Can the short-term memory path learn to carry a memory task's answer at all?
(training/notebook/results-recipes-1-19.md, "Ninth recipe")

The training runs of the eighth and ninth recipes never taught the memory to
carry the answer of cue or hidden to the decision steps. This drill takes
everything else away: the checkpoint's towers and projector are frozen and
run once (X_t of every step up to the last decision step is cached), the
long-term vault, the LLM and the action expert are left out, and only

  C_s (eq. 3) -> short vault (eq. 4-5) -> seeker top-K (eq. 6-7)
    -> F_v (eq. 8) -> a fresh goal pointer (perception.GoalPointer)

is trained, by the candidate cross-entropy at the decision steps alone
(lamem_train/decision.py), many epochs over a small set, AdamW, clip 1.0.
It prints the held-out candidate accuracy per epoch (chance about 0.33).
--tokens sets the curator's N_s (4: the checkpoint's own curator; another
square: a fresh one; 0: no curator, the vault stores X_t itself, 64 tokens,
the upper bound of what the unit can hold).

The tenth recipe's switches take the path apart (training/notebook/training-recipes-1-19.md, "Tenth
recipe"): --oracle (the lit intro frame's unit alone), --top-k, --position
and --time-code (sine-cosine codes of where a token is and when a unit was
written), --readout lookup (each patch attends to the memory tokens),
--former checkpoint|fresh|none, --cache.

Usage: /usr/bin/python3 training/lab/memory_drill.py --checkpoint runs/d1_s4/checkpoint \\
           --train data/probe_lin --test data/probe_mem --task cue --tokens 0 --epochs 6 --lr 3e-4
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # training/
from lamem_train import runtime_env  # noqa: E402

if __name__ == "__main__":
    runtime_env.ensure()

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import torch  # noqa: E402

from eval_open_loop import load_inputs  # noqa: E402
from lamem_ref import memory as mem  # noqa: E402
from lamem_ref.vision import encode_image  # noqa: E402
from lamem_train import decision, perception  # noqa: E402
from lamem_train.build_model import region_centres, sincos_2d, sincos_at  # noqa: E402
from lamem_train.grad_vault import GradVault  # noqa: E402

LIT_STEPS = 4  # cue's lamp is on during steps 0-3 of its intro (services/tabletop/tasks/cue.cc kLit)


@torch.no_grad()
def cache(model, cfg, tok, episodes, task):
    """-> [(X_t per step up to the last decision step, instruction embeddings,
    [(t, candidate patch indices, index of the goal among them)])]."""
    grid = cfg.image_size // cfg.vision[0].patch
    out = []
    for ep in episodes:
        if ep.task != task:
            continue
        dec = decision.decision_steps(ep, 3)
        if not dec:
            continue
        instr = model.llm.embed_tokens(torch.as_tensor(tok.encode(ep.instruction)))
        xs = [encode_image(model.vision, model.projector, ep.images[t]) for t in range(dec[-1] + 1)]
        items = []
        for t in dec:
            g, cands = decision.candidates(ep, t)
            cells, _ = perception._cell(ep.objects[t][cands, 2:4], cfg.image_size, grid)
            items.append((t, cells, cands.index(g)))
        out.append((xs, instr, items))
    return out


def mean_token_norm(data):
    """Mean norm of the first step's tokens over the cached episodes."""
    return float(torch.cat([xs[0] for xs, _, _ in data]).norm(dim=-1).mean())


def add_position(data, scale):
    """X_t + scale * a sine-cosine code whose rows have the tokens' mean norm,
    in place: what the drill's read-out gains if every token said where it is."""
    x0 = data[0][0][0]
    pe = sincos_2d(math.isqrt(x0.shape[0]), x0.shape[1])
    pe = pe * (scale * mean_token_norm(data) / pe.norm(dim=-1).mean())
    for xs, _, _ in data:
        xs[:] = [x + pe for x in xs]


def cached(args, model, cfg, tok, episodes, data):
    """cache() of these episodes, read from / written to --cache when given."""
    if not args.cache:
        return cache(model, cfg, tok, episodes, args.task)
    tag = "_".join(os.path.basename(os.path.normpath(p)) for p in (args.checkpoint, data)) + f"_{args.task}.pt"
    path = os.path.join(args.cache, tag)
    stamp = [os.path.getmtime(os.path.join(args.checkpoint, "model.safetensors")), os.path.getmtime(data), len(episodes)]
    if os.path.exists(path):
        saved = torch.load(path)
        if saved["stamp"] == stamp:
            return saved["items"]
    items = cache(model, cfg, tok, episodes, args.task)
    os.makedirs(args.cache, exist_ok=True)
    torch.save(dict(stamp=stamp, items=items), path)
    return items


class Lookup(torch.nn.Module):
    """A read-out in which every patch of the current frame looks its own
    evidence up in the memory tokens (one attention head, patch -> memory),
    as X_t's tokens can in the weaver's causal sequence, where the memory
    tokens come first (eq. 9): logits_p = w . softmax(q(x_p) k(M)^T / sqrt d) v(M).
    The GoalPointer instead asks the mean of the memory tokens for one
    vector and compares it with every patch."""

    def __init__(self, dim, d=64):
        super().__init__()
        self.q, self.k, self.v = (torch.nn.Linear(dim, d) for _ in range(3))
        self.w = torch.nn.Linear(d, 1)
        self.scale = d ** -0.5

    def forward(self, m, x):
        """m [B, L, C], x [B, P, C] -> logits [B, P]."""
        a = torch.softmax(torch.einsum("bpd,bld->bpl", self.q(x), self.k(m)) * self.scale, -1)
        return self.w(torch.einsum("bpl,bld->bpd", a, self.v(m)))[..., 0]


class PoolCurator(torch.nn.Module):
    """--curator pool: C_s's adaptive average pooling P of X_t to the N_s
    grid alone, without parameters. (--curator residual is the model's own
    C_s with memory.curator_residual, started as P.)"""

    def __init__(self, cfg):
        super().__init__()
        self.cfg = cfg

    def forward(self, x):
        n_i, c = x.shape
        g, s = math.isqrt(n_i), math.isqrt(self.cfg.n_short_tokens)
        return torch.nn.functional.adaptive_avg_pool2d(x.t().reshape(1, c, g, g), s).reshape(c, s * s).t()


class WeaverReadout(torch.nn.Module):
    """The checkpoint's own weaver and LLM as the read-out (eq. 9):
    S = [BOS; M + b_s; X_t; prompt; Q_action], then a fresh linear score on
    the LLM's output at each patch of X_t. Whether the real reasoner, with
    its RoPE and causal attention, can look the memory up per patch; the LLM
    and the weaver are trained with the rest."""

    def __init__(self, model, dim):
        super().__init__()
        self.llm, self.weaver = model.llm, model.weaver
        self.w = torch.nn.Linear(dim, 1)

    def forward(self, m, x, instr):
        """m [L, C], x [P, C], instr [T, C] (BOS first) -> logits [P]."""
        seq = torch.cat([instr[:1], m + self.weaver.b_s, x, instr[1:], self.weaver.action_queries], 0)
        h = self.llm(seq)
        return self.w(h[1 + m.shape[0]:1 + m.shape[0] + x.shape[0]])[..., 0]


class Drill:
    def __init__(self, model, cfg, tokens, top_k=None, oracle=False, readout="pointer", former="checkpoint",
                 slot_std=0.02, time_code=0.0, token_norm=1.0, slots=0, slot_init="normal", zero=(), anchor=0.0, time_kind="mean", curator="learned", capacity=0):
        self.cfg = cfg
        self.capacity = capacity or cfg.memory.capacity
        self.use_former = former != "none"
        self.top_k = top_k or cfg.memory.top_k
        self.oracle = oracle
        self.time_code, self.token_norm = time_code, token_norm
        self.time_kind = time_kind
        half = cfg.llm.hidden // 2  # steps run to about 100, hence base 1000 (sincos_2d's patches use 10000)
        self.time_freq = torch.exp(-math.log(1000.0) * torch.arange(half, dtype=torch.float32) / half)
        self.seeker, self.former = model.seeker, model.condenser.short
        if former == "fresh":
            self.former = mem.Former(model.curator.cfg, slots or cfg.memory.n_short_latents)
            with torch.no_grad():
                self.former.slots.normal_(0.0, slot_std)
                if slot_init == "grid":  # each slot starts as the position code of its own region of the frame
                    n, c = self.former.slots.shape
                    code = sincos_at(*region_centres(n, cfg.image_size // cfg.vision[0].patch), c)
                    self.former.slots.copy_(code * (token_norm / code.norm(dim=-1, keepdim=True)))
                if slot_init == "pool":  # T_s + the retrieved units' tokens pooled to one region per slot
                    self.former.slots.zero_()
                if anchor:  # first block's q and k start as anchor * I: a slot attends where its code matches a token's
                    qkv, c = self.former.blocks[0].attn.qkv, self.former.slots.shape[1]
                    qkv.weight[:2 * c] = anchor * torch.eye(c).repeat(2, 1)
                    qkv.bias[:2 * c] = 0.0
        self.pool = slot_init == "pool"
        self.curator = None
        if tokens and curator == "pool":
            self.curator = PoolCurator(dataclasses.replace(model.curator.cfg, n_short_tokens=tokens))
        elif tokens and curator == "residual":  # v_s = P + SE(P), the SE path started at 0 (build_model does the same)
            self.curator = mem.Curator(dataclasses.replace(model.curator.cfg, n_short_tokens=tokens, curator_residual=True))
            with torch.no_grad():
                self.curator.expand.weight.zero_()
                self.curator.expand.bias.zero_()
        elif tokens:
            self.curator = mem.Curator(dataclasses.replace(model.curator.cfg, n_short_tokens=tokens))
            if tokens == cfg.memory.n_short_tokens:
                self.curator.load_state_dict(model.curator.state_dict())
        self.readout = readout
        self.pointer = {"pointer": lambda: perception.GoalPointer(cfg.llm.hidden), "lookup": lambda: Lookup(cfg.llm.hidden),
                        "weaver": lambda: WeaverReadout(model, cfg.llm.hidden)}[readout]()
        with torch.no_grad():  # --zero: start these layers at 0, so the first logits are all equal (loss ln 3)
            for layer in zero:
                lin = self.pointer.w if layer == "readout" else self.former.proj
                lin.weight.zero_()
                lin.bias.zero_()
        self.params = (list(self.seeker.parameters()) + (list(self.former.parameters()) if self.use_former else []) +
                       list(self.pointer.parameters()) + (list(self.curator.parameters()) if self.curator else []))

    def episode(self, ep):
        """-> (mean candidate cross-entropy over the decision steps, hits,
        share of the lit steps' weight in the retrieved values per decision,
        spread of the memory tokens per decision: their mean distance from
        their mean over its norm, 0 when every token says the same)."""
        xs, instr, items = ep
        vault = GradVault(self.capacity)
        dec = {t: (c, g) for t, c, g in items}
        losses, hits, lit, spread = [], [], [], []
        for t, x in enumerate(xs):
            if t in dec:
                q_t = self.seeker(x, instr)
                if self.oracle:   # the lit intro frame's unit alone, no vault, no retrieval
                    units = [dict(value=self.curator(xs[0]) if self.curator else xs[0], w={0: 1.0})]
                else:
                    idx, _, _ = mem.top_k(mem.row_mean(q_t.detach()), vault, min(self.top_k, len(vault.units)))
                    units = [vault.units[i] for i in idx]
                z = torch.cat([u["value"] + self.when(u) for u in units], 0)
                m = (self.pooled_former(q_t, z, len(units)) if self.pool else self.former(q_t, z)) if self.use_former else z
                spread.append(float((m - m.mean(0)).norm(dim=-1).mean() / m.mean(0).norm().clamp_min(1e-12)))
                lit.append(sum(w for u in units for s, w in u["w"].items() if s < LIT_STEPS) / len(units))
                cells, g = dec[t]
                logits = (self.pointer(m, x, instr) if self.readout == "weaver" else self.pointer(m[None], x[None])[0])[cells]
                losses.append(torch.nn.functional.cross_entropy(logits[None], torch.tensor([g])))
                hits.append(int(logits.argmax()) == g)
            vault.append_mean_key(t, self.curator(x) if self.curator else x)
        return torch.stack(losses).mean(), hits, lit, spread

    def pooled_former(self, q, z, n_units):
        """F_v of eq. 8 with its slot rows started at T_s + pool(Z): the
        retrieved units' tokens average-pooled to one grid region per slot
        (mem.Curator's pooling), then averaged over the units."""
        f = self.former
        rows = z.shape[0] // n_units
        g, s = math.isqrt(rows), math.isqrt(f.n_slots)
        grid = z.reshape(n_units, g, g, -1).permute(0, 3, 1, 2)
        pooled = torch.nn.functional.adaptive_avg_pool2d(grid, s).flatten(2).transpose(1, 2).mean(0)
        ctx = torch.cat([q, z], 0)
        seq = torch.cat([ctx, f.slots + pooled], 0)
        allow = mem.slot_mask(ctx.shape[0], f.n_slots)
        for blk in f.blocks:
            seq = blk(seq, allow)
        return f.proj(f.norm(seq[-f.n_slots:]))

    def when(self, unit):
        """--time-code: a 1-D sine-cosine code of when the unit was written,
        added to its tokens as it is read, as long as a token times the
        --time-code scale; 0 without. --time-kind mean: of its steps'
        weighted mean (the tenth recipe's rows); midpoint: the model's own
        memory.time_code (lamem_ref.memory.time_code, the unit's
        (first + last) / 2), what the C++ memory computes."""
        if not self.time_code:
            return 0.0
        if self.time_kind == "midpoint":
            code = mem.time_code(unit["first"], unit["last"], self.time_freq.numel() * 2, 1.0)
        else:
            step = sum(s * w for s, w in unit["w"].items())
            code = torch.cat([(step * self.time_freq).sin(), (step * self.time_freq).cos()])
        return code * (self.time_code * self.token_norm / code.norm())

    @torch.no_grad()
    def accuracy(self, data):
        """-> (candidate accuracy, mean lit-step share of the retrieved values,
        mean spread of the memory tokens)."""
        runs = [self.episode(ep) for ep in data]
        hits, lit, spread = ([v for r in runs for v in r[i]] for i in (1, 2, 3))
        return sum(hits) / max(1, len(hits)), sum(lit) / max(1, len(lit)), sum(spread) / max(1, len(spread))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--train", required=True, help="demonstrations to fit")
    ap.add_argument("--test", required=True, help="held-out demonstrations")
    ap.add_argument("--task", default="cue", choices=sorted(decision.CANDIDATE_KIND))
    ap.add_argument("--tokens", type=int, default=4, help="curator N_s (a square), 0: store X_t itself")
    ap.add_argument("--curator", default="learned", choices=("learned", "pool", "residual"),
                    help="with --tokens N > 0: C_s as in the model (the checkpoint's when N is its N_s, else fresh), "
                         "its pooling alone (PoolCurator), or the residual C_s of memory.curator_residual started "
                         "as its pooling")
    ap.add_argument("--capacity", type=int, default=0, help="vault capacity L (0: the checkpoint's)")
    ap.add_argument("--top-k", type=int, default=0, help="units retrieved (0: the checkpoint's K; >= L: all)")
    ap.add_argument("--oracle", action="store_true",
                    help="F_v reads the lit intro frame's unit alone (no vault): can F_v and the pointer bind at all?")
    ap.add_argument("--readout", default="pointer", choices=("pointer", "lookup", "weaver"),
                    help="pointer: perception.GoalPointer from the memory tokens' mean; lookup: each patch attends "
                         "to the memory tokens (Lookup); weaver: the checkpoint's LLM over the weaver's sequence, "
                         "a linear score per patch (WeaverReadout)")
    ap.add_argument("--former", default="checkpoint", choices=("checkpoint", "fresh", "none"),
                    help="F_v: the checkpoint's, a freshly initialised one, or none (the read-out sees the retrieved "
                         "units themselves)")
    ap.add_argument("--slots", type=int, default=0, help="with --former fresh: its number of slots L_s (0: the config's)")
    ap.add_argument("--slot-std", type=float, default=0.02, help="with --former fresh: std of the slots' init T_s")
    ap.add_argument("--slot-init", default="normal", choices=("normal", "grid", "pool"),
                    help="with --former fresh: slots T_s from N(0, slot-std), or each the 2-D sine-cosine code of "
                         "its own region of the frame, as long as a token, or (pool) 0 plus the retrieved units' tokens pooled to "
                         "one region per slot (a square number of slots)")
    ap.add_argument("--anchor", type=float, default=0.0,
                    help="with --former fresh: start the first block's query and key maps as this times I, so that "
                         "(with --slot-init grid and --position) each slot first pools its own region")
    ap.add_argument("--former-lr", type=float, default=1.0, help="F_v's learning rate relative to --lr (0: frozen)")
    ap.add_argument("--zero", action="append", default=[], choices=("readout", "proj"),
                    help="start the read-out's last layer (readout) or F_v's output Linear (proj) at 0; repeatable")
    ap.add_argument("--time-code", type=float, default=0.0,
                    help="add a sine-cosine code of each retrieved unit's mean step, of this size relative to a token")
    ap.add_argument("--time-kind", default="mean", choices=("mean", "midpoint"),
                    help="--time-code of the unit's weighted mean step, or of its (first + last) / 2 as the "
                         "model's memory.time_code")
    ap.add_argument("--save", help="write the trained read-out's state_dict here")
    ap.add_argument("--init-readout", help="start the read-out from a --save of an earlier drill (a curriculum)")
    ap.add_argument("--epochs", type=int, default=6)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--position", type=float, default=0.0,
                    help="add a fixed 2-D sine-cosine code of this relative size to every cached X_t")
    ap.add_argument("--cache", help="directory for the cached X_t (reused when the checkpoint, data and task match)")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)  # before loading: building the model draws from it, then the fresh heads do
    model, cfg, _, _, _, tok, train_eps = load_inputs(args.checkpoint, args.train, 0, "memory_drill.py")
    test_eps = load_inputs(args.checkpoint, args.test, 0, "memory_drill.py")[-1]
    t0 = time.time()
    train, test = (cached(args, model, cfg, tok, eps, path) for eps, path in ((train_eps, args.train), (test_eps, args.test)))
    if not train or not test:
        sys.exit(f"memory_drill.py: no {args.task} episode with a decision step in --train or --test")
    if args.position:
        for d in (train, test):
            add_position(d, args.position)
    print(f"{len(train)} train / {len(test)} test {args.task} episodes, X_t cached in {time.time() - t0:.0f} s",
          flush=True)
    drill = Drill(model, cfg, args.tokens, args.top_k, args.oracle, args.readout, args.former, args.slot_std,
                  args.time_code, mean_token_norm(train), args.slots, args.slot_init, args.zero, args.anchor, args.time_kind, args.curator, args.capacity)
    if args.init_readout:
        drill.pointer.load_state_dict(torch.load(args.init_readout))
    own = {id(q) for q in drill.former.parameters()} if drill.use_former else set()
    groups = [dict(params=[q for q in drill.params if id(q) not in own], lr=args.lr),
              dict(params=[q for q in drill.params if id(q) in own], lr=args.lr * args.former_lr)]
    opt = torch.optim.AdamW([g for g in groups if g["params"]], lr=args.lr, weight_decay=0.01)
    acc, lit, spread = drill.accuracy(test)
    print(f"epoch 0: held-out candidate accuracy {acc:.3f}, lit steps' share of the retrieved values {lit:.3f}, "
          f"memory tokens' spread {spread:.3f}", flush=True)
    gen = torch.Generator().manual_seed(0)
    for e in range(args.epochs):
        t0, total = time.time(), 0.0
        for i in torch.randperm(len(train), generator=gen).tolist():
            loss = drill.episode(train[i])[0]
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(drill.params, 1.0)
            opt.step()
            total += float(loss)
        acc, _, spread = drill.accuracy(test)
        print(f"epoch {e + 1}: train loss {total / len(train):.3f} (ln 3 = 1.099), held-out candidate accuracy "
              f"{acc:.3f}, spread {spread:.3f} ({time.time() - t0:.0f} s)", flush=True)
    if args.save:
        torch.save(drill.pointer.state_dict(), args.save)


if __name__ == "__main__":
    main()
