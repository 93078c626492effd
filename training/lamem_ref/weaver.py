"""Latent memory weaver + reasoner (paper eq. 9, with the robot's state):
S_t = [BOS; M_short + 1 b_s^T; M_long + 1 b_l^T; X_t; s_t; I; Q_action],
Z_action = VLM(S_t)[-N_a:]. The BOS token of the tokenized prompt goes
first, the rest of the prompt after X_t and the state token s_t (the
encoder's state projector over the normalised proprioceptive vector; absent
for a checkpoint that declares no state). A switched-off vault (None) leaves
its tokens out. Mirrors services/reasoner/weaver.h.

With memory.gate "tanh" the memory tokens are not rows of S_t: S_t is the
sequence without memory, and [M_short + b_s; M_long + b_l] enter the LLM
through its gated memory attention (llm.py; docs/MODEL.md "Memory gate")."""

import torch
import torch.nn as nn


class Weaver(nn.Module):
    def __init__(self, lc, gated=False):
        super().__init__()
        self.gated = gated
        self.b_s = nn.Parameter(torch.zeros(lc.hidden))
        self.b_l = nn.Parameter(torch.zeros(lc.hidden))
        self.action_queries = nn.Parameter(torch.zeros(lc.n_action_queries, lc.hidden))

    def sequence(self, llm, prompt_ids, x_t, m_short=None, m_long=None, s_t=None):
        if self.gated:
            m_short = m_long = None
        emb = llm.embed_tokens(torch.as_tensor(prompt_ids, dtype=torch.long))
        parts = [emb[:1]]
        if m_short is not None:
            parts.append(m_short + self.b_s)
        if m_long is not None:
            parts.append(m_long + self.b_l)
        parts.append(x_t)
        if s_t is not None:
            parts.append(s_t.reshape(-1, x_t.shape[-1]))
        parts += [emb[1:], self.action_queries]
        return torch.cat(parts, 0)

    def forward(self, llm, prompt_ids, x_t, m_short=None, m_long=None, probs=None, s_t=None, gate=None,
                hidden=None):
        """probs, gate: see Llama.forward (training-only); s_t: the state token [1, C] or None;
        hidden: a dict that receives the LLM's output over the whole sequence as hidden["h"] (training-only)."""
        s = self.sequence(llm, prompt_ids, x_t, m_short, m_long, s_t)
        memory = None
        if self.gated:
            rows = ([m_short + self.b_s] if m_short is not None else []) + \
                   ([m_long + self.b_l] if m_long is not None else [])
            memory = torch.cat(rows, 0) if rows else None
        h = llm(s, probs, memory, gate)
        if hidden is not None:
            hidden["h"] = h
        return h[-self.action_queries.shape[0]:]
