"""The whole LaMem-VLA reference: state_dict keys vision.<i>.*, projector.*,
state_projector.* (only when the config declares a state), llm.*, weaver.*,
action_expert.* (and the memory engineer's curator.*, seeker.*, condenser.*
from memory.py)."""

import torch
import torch.nn as nn

from .action_expert import DiT
from .config import memory_gated, state_dim
from .llm import Llama
from .vision import Projector, ViT
from .weaver import Weaver


class LaMemVLA(nn.Module):
    def __init__(self, cfg, with_memory=True):
        super().__init__()
        self.cfg = cfg
        self.vision = nn.ModuleList([ViT(v, cfg.image_size) for v in cfg.vision])
        f = sum(v.width for v in cfg.vision)
        self.projector = Projector(f, cfg.llm.hidden)
        # s_t = W q_norm + b: the robot's normalised state as one token of S_t
        # (services/encoder/state_projector.h).
        if state_dim(cfg) > 0:
            self.state_projector = nn.Linear(state_dim(cfg), cfg.llm.hidden)
        gated = with_memory and memory_gated(cfg)
        self.llm = Llama(cfg.llm, gated)
        self.weaver = Weaver(cfg.llm, gated)
        self.action_expert = DiT(cfg.action_expert, cfg.llm.hidden, cfg.llm.n_action_queries)
        if with_memory:
            from . import memory as mem
            m = cfg.memory
            mc = mem.MemoryConfig(hidden=cfg.llm.hidden, n_short_tokens=m.n_short_tokens, capacity=m.capacity,
                                  top_k=m.top_k, n_query_slots=m.n_query_slots, n_short_latents=m.n_short_latents,
                                  n_long_latents=m.n_long_latents, heads=m.heads, mlp_ratio=m.mlp_ratio,
                                  blocks=m.blocks, use_short=m.use_short, use_long=m.use_long,
                                  time_code=float(getattr(m, "time_code", 0.0)),
                                  curator_residual=bool(getattr(m, "curator_residual", False)))
            mw = mem.MemoryWeights(mc)
            # Register the memory modules at the top level (curator.*, seeker.*, condenser.*).
            for name, child in mw.named_children():
                self.add_module(name, child)


def randomize_(model, seed, scale=1.0):
    """Seeded, non-degenerate init for untrained checkpoints and parity
    fixtures: weights ~ N(0, 1/fan_in), biases ~ N(0, 0.02), norm weights
    1 + N(0, 0.1), LayerScale 0.5 + N(0, 0.1), embeddings and tokens N(0, 0.5)."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for name, p in model.named_parameters():
            r = torch.randn(p.shape, generator=g)
            leaf = name.rsplit(".", 1)[-1]
            if "norm" in name and leaf == "weight":
                p.copy_(1.0 + 0.1 * r)
            elif leaf == "gamma":
                p.copy_(0.5 + 0.1 * r)
            elif leaf == "bias":
                p.copy_(0.02 * r)
            elif p.dim() >= 2 and leaf == "weight":
                fan_in = p[0].numel()
                p.copy_(r * scale / fan_in ** 0.5)
            else:
                p.copy_(0.5 * r)
