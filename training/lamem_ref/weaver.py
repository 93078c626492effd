"""Latent memory weaver + reasoner (paper eq. 9):
S_t = [BOS; M_short + 1 b_s^T; M_long + 1 b_l^T; X_t; I; Q_action],
Z_action = VLM(S_t)[-N_a:]. The BOS token of the tokenized prompt goes
first, the rest of the prompt after X_t. A switched-off vault (None) leaves
its tokens out. Mirrors services/reasoner/weaver.h."""

import torch
import torch.nn as nn


class Weaver(nn.Module):
    def __init__(self, lc):
        super().__init__()
        self.b_s = nn.Parameter(torch.zeros(lc.hidden))
        self.b_l = nn.Parameter(torch.zeros(lc.hidden))
        self.action_queries = nn.Parameter(torch.zeros(lc.n_action_queries, lc.hidden))

    def sequence(self, llm, prompt_ids, x_t, m_short=None, m_long=None):
        emb = llm.embed_tokens(torch.as_tensor(prompt_ids, dtype=torch.long))
        parts = [emb[:1]]
        if m_short is not None:
            parts.append(m_short + self.b_s)
        if m_long is not None:
            parts.append(m_long + self.b_l)
        parts += [x_t, emb[1:], self.action_queries]
        return torch.cat(parts, 0)

    def forward(self, llm, prompt_ids, x_t, m_short=None, m_long=None, probs=None):
        """probs: see Llama.forward (training-only)."""
        s = self.sequence(llm, prompt_ids, x_t, m_short, m_long)
        h = llm(s, probs)
        return h[-self.action_queries.shape[0]:]
