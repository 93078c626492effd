"""Builds the model for a training variant and its training init."""

import math

import torch
import torch.nn as nn

from lamem_ref.ablations import PolicyMemory
from lamem_ref.model import LaMemVLA
from lamem_train.variants import raw_memory


def build(cfg, mode, seed):
    """LaMemVLA for cfg (a variant's config), plus policy_memory.* for the
    ablations; raw_retrieval and weaver_raw drop the condenser (it would get
    no gradient).
    Init: PyTorch defaults, then N(0, 0.02) for the learned tokens and
    position tables the reference leaves at zero (class/register tokens,
    ViT positions, action queries, DiT positions, null condition), so no two
    tokens start identical. Deterministic in seed.

    The ViTs' patch rows of pos_embed start from a fixed 2-D sine-cosine
    table (sincos_2d), not from N(0, 0.02): a table that small next to the
    patch embeddings (std about 0.5) stayed small through training, and the
    towers' tokens did not say where they were (a linear read-out of a token's
    column from X_t: R^2 0.04 on tiny-tabletop). Three identical bowls then
    look the same to every reader, and no memory can say which one was lit
    (training/notebook/results-recipes-1-19.md, "Tenth recipe"). The table stays a learned parameter,
    so checkpoints and the C++ encoder are unchanged.

    With memory.curator_residual, the curator's expand layer starts at 0, so
    v_s = P + 0: a unit is first the pooled X_t itself."""
    torch.manual_seed(seed)
    model = LaMemVLA(cfg, with_memory=True)
    if mode is not None:
        model.policy_memory = PolicyMemory(cfg, mode)
    if raw_memory(cfg) and hasattr(model, "condenser"):
        model.condenser = nn.Module()
    g = torch.Generator().manual_seed(seed + 1)
    with torch.no_grad():
        for name, p in model.named_parameters():
            leaf = name.rsplit(".", 1)[-1]
            if leaf in ("cls_token", "reg_token", "pos_embed", "action_queries", "positional_embedding",
                        "uncondition"):
                p.copy_(torch.randn(p.shape, generator=g) * 0.02)
        if getattr(cfg.memory, "curator_residual", False) and hasattr(model, "curator"):
            model.curator.expand.weight.zero_()  # v_s = P at init: the pooled evidence itself
            model.curator.expand.bias.zero_()
        for vit in model.vision:
            grid = vit.grid
            vit.pos_embed[0, -grid * grid:] = sincos_2d(grid, vit.pos_embed.shape[-1])  # patch rows follow the class row
    return model


def sincos_2d(grid, dim):
    """[grid*grid, dim] fixed 2-D sine-cosine position code, patches in raster
    order (as in MAE: a quarter of the channels each for sin/cos of the row and
    of the column, geometric frequencies from 1 to 1/10000). Entries in [-1, 1]."""
    r, c = torch.meshgrid(torch.arange(grid, dtype=torch.float32), torch.arange(grid, dtype=torch.float32),
                          indexing="ij")
    return sincos_at(r.reshape(-1), c.reshape(-1), dim)


def sincos_at(rows, cols, dim):
    """[n, dim]: sincos_2d's code at (possibly fractional) patch coordinates."""
    q = dim // 4
    assert 4 * q == dim, f"sincos_2d needs a width divisible by 4, got {dim}"
    freq = torch.exp(-math.log(10000.0) * torch.arange(q, dtype=torch.float32) / q)
    ang_r, ang_c = rows.reshape(-1, 1) * freq, cols.reshape(-1, 1) * freq
    return torch.cat([ang_r.sin(), ang_r.cos(), ang_c.sin(), ang_c.cos()], 1)


def region_centres(n, grid):
    """(rows, cols) of n regions tiling a grid x grid patch grid, r x c regions
    with r = floor(sqrt(n)) rows, raster order, in patch coordinates."""
    r = max(1, math.isqrt(n))
    c = -(-n // r)
    i = torch.arange(n, dtype=torch.float32)
    return (torch.div(i, c, rounding_mode="floor") + 0.5) * (grid / r) - 0.5, (i % c + 0.5) * (grid / c) - 0.5
