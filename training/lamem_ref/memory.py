"""PyTorch reference of LaMem-VLA's memory modules (paper §3.3-3.4).

Curator (C_s, eq. 3), Vault (eq. 4-5), Seeker (eq. 6-7), Condenser (eq. 8) and
a per-episode MemoryModule. The C++ library services/memory/ (lamem_memory)
implements the same math; training/fixtures/make_memory_fixtures.py writes golden
outputs of this file that the C++ parity tests compare against (fp32, max abs
error <= 1e-4).

Conventions shared with the C++ code (both sides must agree exactly):
  * Every Linear has a bias. LayerNorm has weight and bias.
  * Cosine similarity is computed in float64 as dot / max(|a| |b|, 1e-8).
  * Vault keys (short: mean of v_s; long: mean of H_action) and the retrieval
    vector q_t = mean(Q_t) are row means accumulated in float64, cast to fp32.
  * Merge (eq. 5): (a + b) * 0.5 in fp32 for keys and values; the merged unit
    gets a fresh unit id; ties in eq. 4 go to the earliest pair.
  * Top-K (eq. 7): rank by cosine descending, ties -> lower index; the chosen
    units are passed on in temporal (vault) order.
  * Attention masks are boolean "allowed" matrices: allow[i, j] means row i
    may attend to column j.
  * Time code (memory.time_code = s > 0, off by default): every row of a
    retrieved unit's value gets s * [sin(m f_j); cos(m f_j)] added as the
    condenser (or raw_retrieval) reads it, m = (first + last) / 2 the unit's
    midpoint step, f_j = 1000^(-j / (C/2)), j < C/2; computed in float64,
    cast to fp32. Keys, and so retrieval and merges, are unchanged.
"""

import math
from dataclasses import dataclass

import torch
import torch.nn as nn
import torch.nn.functional as F

from .nn import Block  # pre-LN block = lamem::nn::TransformerBlock (timm names)



@dataclass
class MemoryConfig:
    hidden: int = 4096           # C (llm.hidden)
    n_short_tokens: int = 16     # N_s, a perfect square
    capacity: int = 16           # L, for both vaults
    top_k: int = 8               # K
    n_query_slots: int = 8       # K_q
    n_short_latents: int = 8     # L_s
    n_long_latents: int = 4      # L_l
    heads: int = 8
    mlp_ratio: float = 4.0
    blocks: int = 2
    use_short: bool = True
    use_long: bool = True
    ln_eps: float = 1e-6         # every LayerNorm in the memory modules
    time_code: float = 0.0       # s of time_code() (0: off)
    curator_residual: bool = False  # C_s with a skip path: v_s = P + SE(P)

    @property
    def mlp_hidden(self):
        return int(self.hidden * self.mlp_ratio)

    @property
    def se_hidden(self):
        """Width of the SE bottleneck's squeeze layer: (C/4)/4, at least 1."""
        return max(1, self.hidden // 16)


def slot_mask(n_ctx, n_slots):
    """Boolean allow-mask for [context; slots] (eq. 6 and eq. 8): slot rows
    attend to every row; context rows attend only to context rows, so the
    slots never perturb the context."""
    n = n_ctx + n_slots
    allow = torch.zeros(n, n, dtype=torch.bool)
    allow[:, :n_ctx] = True
    allow[n_ctx:, :] = True
    return allow


def row_mean(x):
    """Mean over rows, accumulated in float64 (see the module docstring)."""
    return x.double().mean(0).float()


def time_code(first, last, dim, scale):
    """[dim] code of when a unit was written (module docstring): without it a
    reader of several retrieved units cannot tell the intro's from the rest
    (training/notebook/results-recipes-1-19.md, "Tenth recipe", rows I and L). A merged unit covers
    first..last; its midpoint stands for it. Steps run to a few hundred, so
    the slowest frequency is 1/1000 (about 6000 steps per period)."""
    half = dim // 2
    assert 2 * half == dim, f"the time code needs an even width, got {dim}"
    freq = torch.exp(-math.log(1000.0) * torch.arange(half, dtype=torch.float64) / half)
    ang = 0.5 * (first + last) * freq
    return (scale * torch.cat([ang.sin(), ang.cos()])).float()


def evidence(units, cfg, empty):
    """Z of eq. 7: the retrieved units' values in temporal order, each with
    its time code when cfg.time_code > 0 (the value stored in the vault is
    left as it is)."""
    if not units:
        return empty
    if not cfg.time_code:
        return torch.cat([u["value"] for u in units], 0)
    return torch.cat([u["value"] + time_code(u["first"], u["last"], cfg.hidden, cfg.time_code) for u in units], 0)


def cosine(a, b):
    a = a.double()
    b = b.double()
    return float((a * b).sum() / max(float(a.norm() * b.norm()), 1e-8))


class Curator(nn.Module):
    """C_s of eq. 3: adaptive average pooling of the sqrt(N_i) x sqrt(N_i)
    patch grid to a sqrt(N_s) x sqrt(N_s) grid, then an SE bottleneck:
      h = ReLU(P W_r)                      (width C/4)
      e = sigmoid(W_2 ReLU(W_1 mean(h)))   (squeeze width C/16)
      v_s = (h * e) W_x                    (back to width C)
    With cfg.curator_residual, v_s = P + (h * e) W_x (an SE-ResNet block;
    build_model starts W_x at 0, so the unit is first the pooled X_t itself:
    a learned compression in front of the weaver was not read within an
    epoch, raw X_t at once; training/notebook/results-recipes-1-19.md, "Eleventh recipe", W11-W13).
    The long-term unit needs no parameters (H_action is stored as is)."""

    def __init__(self, cfg: MemoryConfig):
        super().__init__()
        c = cfg.hidden
        self.cfg = cfg
        self.reduce = nn.Linear(c, c // 4)
        self.se_fc1 = nn.Linear(c // 4, cfg.se_hidden)
        self.se_fc2 = nn.Linear(cfg.se_hidden, c // 4)
        self.expand = nn.Linear(c // 4, c)

    def forward(self, x):
        n_i, c = x.shape
        g = math.isqrt(n_i)
        s = math.isqrt(self.cfg.n_short_tokens)
        assert g * g == n_i and s * s == self.cfg.n_short_tokens
        grid = x.t().reshape(1, c, g, g)                # tokens in raster order
        p = F.adaptive_avg_pool2d(grid, s).reshape(c, s * s).t()
        h = F.relu(self.reduce(p))
        e = torch.sigmoid(self.se_fc2(F.relu(self.se_fc1(h.mean(0)))))
        v = self.expand(h * e)                          # v_s [N_s, C]
        return p + v if self.cfg.curator_residual else v


class Vault:
    """A bounded, temporally ordered vault (eq. 4-5). Units are dicts with
    id, first, last, count, key [C], value [rows, C]."""

    def __init__(self, capacity):
        self.capacity = capacity
        self.units = []
        self.next_id = 0
        self.merges = 0
        # Smallest gap between the best and second-best adjacent cosine over
        # all merges: fixture generation requires it to be clear of fp32 noise
        # so that C++ and PyTorch pick the same pair.
        self.min_merge_margin = float("inf")

    def last_step(self):
        return self.units[-1]["last"] if self.units else -1

    def append_mean_key(self, step, value):
        assert step > self.last_step(), "steps must increase"
        self.units.append(dict(id=self.next_id, first=step, last=step, count=1,
                               key=row_mean(value), value=value.detach().clone()))
        self.next_id += 1
        while len(self.units) > self.capacity:
            cos = [cosine(self.units[i]["key"], self.units[i + 1]["key"])
                   for i in range(len(self.units) - 1)]
            best = max(range(len(cos)), key=lambda i: (cos[i], -i))  # earliest on ties
            if len(cos) > 1:
                rest = max(c for i, c in enumerate(cos) if i != best)
                self.min_merge_margin = min(self.min_merge_margin, cos[best] - rest)
            a, b = self.units[best], self.units[best + 1]
            merged = dict(id=self.next_id, first=a["first"], last=b["last"],
                          count=a["count"] + b["count"],
                          key=(a["key"] + b["key"]) * 0.5,
                          value=(a["value"] + b["value"]) * 0.5)
            self.next_id += 1
            self.merges += 1
            self.units[best:best + 2] = [merged]

    def adjacent_cosines(self):
        return [cosine(self.units[i]["key"], self.units[i + 1]["key"])
                for i in range(len(self.units) - 1)]


def top_k(q, vault, k):
    """eq. 7: indices of the top-k units by cosine(q, key), returned in
    temporal order, with their scores, and the gap between the k-th and the
    (k+1)-th score (inf when all units are kept). Ties -> lower index."""
    scores = [cosine(q, u["key"]) for u in vault.units]
    order = sorted(range(len(scores)), key=lambda i: (-scores[i], i))
    margin = scores[order[k - 1]] - scores[order[k]] if len(order) > k else float("inf")
    chosen = sorted(order[:k])
    return chosen, [scores[i] for i in chosen], margin


class Seeker(nn.Module):
    """Query builder B of eq. 6 over [Q_con; Q_init], Q_con = [X_t; I]."""

    def __init__(self, cfg: MemoryConfig):
        super().__init__()
        self.cfg = cfg
        self.query_init = nn.Parameter(torch.randn(cfg.n_query_slots, cfg.hidden) * 0.02)
        self.blocks = nn.ModuleList(Block(cfg.hidden, cfg.heads, cfg.mlp_hidden, eps=cfg.ln_eps)
                                    for _ in range(cfg.blocks))
        self.norm = nn.LayerNorm(cfg.hidden, eps=cfg.ln_eps)

    def forward(self, x, instr):
        q_con = torch.cat([x, instr], 0)
        seq = torch.cat([q_con, self.query_init], 0)
        allow = slot_mask(q_con.shape[0], self.cfg.n_query_slots)
        for blk in self.blocks:
            seq = blk(seq, allow)
        return self.norm(seq[-self.cfg.n_query_slots:])    # Q_t [K_q, C]


class Former(nn.Module):
    """A memory former of eq. 8 (F_v or F_c): blocks over [Q_t; Z; T] with
    the slot mask, the last n_slots rows, LayerNorm, Linear(C, C)."""

    def __init__(self, cfg: MemoryConfig, n_slots):
        super().__init__()
        self.n_slots = n_slots
        self.slots = nn.Parameter(torch.randn(n_slots, cfg.hidden) * 0.02)
        self.blocks = nn.ModuleList(Block(cfg.hidden, cfg.heads, cfg.mlp_hidden, eps=cfg.ln_eps)
                                    for _ in range(cfg.blocks))
        self.norm = nn.LayerNorm(cfg.hidden, eps=cfg.ln_eps)
        self.proj = nn.Linear(cfg.hidden, cfg.hidden)

    def forward(self, q, z):
        ctx = torch.cat([q, z], 0)                        # z may have 0 rows
        seq = torch.cat([ctx, self.slots], 0)
        allow = slot_mask(ctx.shape[0], self.n_slots)
        for blk in self.blocks:
            seq = blk(seq, allow)
        return self.proj(self.norm(seq[-self.n_slots:]))


class Condenser(nn.Module):
    def __init__(self, cfg: MemoryConfig):
        super().__init__()
        if cfg.use_short:
            self.short = Former(cfg, cfg.n_short_latents)
        if cfg.use_long:
            self.long = Former(cfg, cfg.n_long_latents)


class MemoryWeights(nn.Module):
    """Holds every parameter under the names the C++ loader reads:
    curator.*, seeker.*, condenser.short.*, condenser.long.*."""

    def __init__(self, cfg: MemoryConfig):
        super().__init__()
        self.cfg = cfg
        if cfg.use_short:
            self.curator = Curator(cfg)
        if cfg.use_short or cfg.use_long:
            self.seeker = Seeker(cfg)
        self.condenser = Condenser(cfg)


class MemoryModule:
    """Per-episode memory: read(t) uses the vaults holding steps < t;
    write(t) appends step t's units after its action tokens exist."""

    def __init__(self, weights: MemoryWeights):
        self.w = weights
        self.cfg = weights.cfg
        self.short = Vault(self.cfg.capacity)
        self.long = Vault(self.cfg.capacity)

    @torch.no_grad()
    def read(self, step, x, instr):
        cfg = self.cfg
        assert self.short.last_step() < step and self.long.last_step() < step
        empty = torch.zeros(0, cfg.hidden)
        trace = {}
        if not (cfg.use_short or cfg.use_long):
            return empty, empty, trace
        q_t = self.w.seeker(x, instr)
        q = row_mean(q_t)
        outs = []
        for name, use, vault, former in (("short", cfg.use_short, self.short, "short"),
                                         ("long", cfg.use_long, self.long, "long")):
            if not use:
                outs.append(empty)
                continue
            idx, scores, margin = top_k(q, vault, cfg.top_k)
            z = evidence([vault.units[i] for i in idx], cfg, empty)
            outs.append(getattr(self.w.condenser, former)(q_t, z))
            trace[name] = dict(ids=[vault.units[i]["id"] for i in idx], scores=scores,
                               size=len(vault.units), margin=margin)
        return outs[0], outs[1], trace

    @torch.no_grad()
    def write(self, step, x, h_action):
        if self.cfg.use_short:
            self.short.append_mean_key(step, self.w.curator(x))
        if self.cfg.use_long:
            self.long.append_mean_key(step, h_action)
