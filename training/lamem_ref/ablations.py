"""The two memory-consumption ablations of the paper's Table 4 (config
memory.consumer "policy_side" / "raw_retrieval"; the C++ engine runs both:
services/action_expert/policy_memory.h, docs/MODEL.md "Memory consumers"):

  * policy_side: the condensed memory tokens [M_short; M_long] (eq. 8) are not
    woven into the VLM sequence (eq. 9 sees no memory); they are given to the
    action expert as extra conditioning tokens next to Z_action.
  * raw_retrieval: no condenser; the retrieved units themselves (eq. 7's Z:
    the top-K short values, K x N_s rows, then the top-K long values,
    K x N_a rows, each in temporal order) are the action expert's extra
    conditioning tokens.

In both, the extra tokens enter the DiT exactly like Z_action does (eq. 10,
CogACT's in-sequence conditioning): a Linear(C, hidden) embedding plus the
timestep embedding plus a learned position per token slot, placed before
the Z_action tokens. The DiT has no attention mask, so every action token
sees them. State-dict keys: policy_memory.embed.*, policy_memory.pos.
"""

import torch
import torch.nn as nn

from .action_expert import timestep_embedding

MODES = ("policy_side", "raw_retrieval")


def n_slots(cfg, mode):
    """Most extra conditioning rows the mode can produce."""
    m = cfg.memory
    if mode == "policy_side":
        return (m.n_short_latents if m.use_short else 0) + (m.n_long_latents if m.use_long else 0)
    if mode == "raw_retrieval":
        return m.top_k * ((m.n_short_tokens if m.use_short else 0) + (cfg.llm.n_action_queries if m.use_long else 0))
    raise ValueError(f"unknown ablation mode {mode!r} (known: {', '.join(MODES)})")


class PolicyMemory(nn.Module):
    """Embeds memory rows [n, C] into DiT conditioning tokens [n, hidden].
    Slot positions: short rows use pos[0:], long rows pos[short_slots:], so a
    row keeps its slot while a vault is still filling up."""

    def __init__(self, cfg, mode):
        super().__init__()
        self.mode = mode
        m = cfg.memory
        if mode == "policy_side":
            self.short_slots = m.n_short_latents if m.use_short else 0
        else:
            self.short_slots = m.top_k * m.n_short_tokens if m.use_short else 0
        self.embed = nn.Linear(cfg.llm.hidden, cfg.action_expert.hidden)
        self.pos = nn.Parameter(torch.randn(n_slots(cfg, mode), cfg.action_expert.hidden) * 0.02)

    def tokens(self, short_rows, long_rows):
        """short_rows [n_s, C] and long_rows [n_l, C] (either may be None or
        have 0 rows) -> [n_s + n_l, hidden] (before the timestep embedding)."""
        parts, pos = [], []
        if short_rows is not None and short_rows.shape[0]:
            parts.append(short_rows)
            pos.append(self.pos[:short_rows.shape[0]])
        if long_rows is not None and long_rows.shape[0]:
            parts.append(long_rows)
            pos.append(self.pos[self.short_slots:self.short_slots + long_rows.shape[0]])
        if not parts:
            return None
        return self.embed(torch.cat(parts, 0)) + torch.cat(pos, 0)


def dit_forward(dit, x, t, z, extra=None):
    """lamem_ref.action_expert.DiT.forward with extra conditioning tokens
    (from PolicyMemory.tokens, or None = plain DiT) placed before Z_action:
    [extra + t_emb; Linear(Z_action) + t_emb; Linear(a_n)] (+ positions)."""
    if extra is None:
        return dit(x, t, z)
    temb = dit.t_embedder.mlp(timestep_embedding(t))
    prefix = dit.z_embedder.linear(z) + temb
    s = torch.cat([prefix, dit.x_embedder.linear(x)], 0) + dit.positional_embedding
    s = torch.cat([extra + temb, s], 0)
    for blk in dit.blocks:
        s = blk(s)
    out = dit.final_layer.linear(dit.final_layer.norm_final(s))
    return out[-dit.ac.horizon:]
