"""Builds the model for a training variant and its training init."""

import torch
import torch.nn as nn

from lamem_ref.ablations import PolicyMemory
from lamem_ref.model import LaMemVLA


def build(cfg, mode, seed):
    """LaMemVLA for cfg (a variant's config), plus policy_memory.* for the
    ablations; raw_retrieval drops the condenser (it would get no gradient).
    Init: PyTorch defaults, then N(0, 0.02) for the learned tokens and
    position tables the reference leaves at zero (class/register tokens,
    ViT positions, action queries, DiT positions, null condition), so no two
    tokens start identical. Deterministic in seed."""
    torch.manual_seed(seed)
    model = LaMemVLA(cfg, with_memory=True)
    if mode is not None:
        model.policy_memory = PolicyMemory(cfg, mode)
    if mode == "raw_retrieval" and hasattr(model, "condenser"):
        model.condenser = nn.Module()
    g = torch.Generator().manual_seed(seed + 1)
    with torch.no_grad():
        for name, p in model.named_parameters():
            leaf = name.rsplit(".", 1)[-1]
            if leaf in ("cls_token", "reg_token", "pos_embed", "action_queries", "positional_embedding",
                        "uncondition"):
                p.copy_(torch.randn(p.shape, generator=g) * 0.02)
    return model
