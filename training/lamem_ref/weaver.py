"""Latent memory weaver + reasoner (paper eq. 9, with the robot's state):
S_t = [BOS; M_short + 1 b_s^T; M_long + 1 b_l^T; X_t; s_t; I; Q_action],
Z_action = VLM(S_t)[-N_a:]. The BOS token of the tokenized prompt goes
first, the rest of the prompt after X_t and the state token s_t (the
encoder's state projector over the normalised proprioceptive vector; absent
for a checkpoint that declares no state). A switched-off vault (None) leaves
its tokens out. Mirrors services/reasoner/weaver.h."""

import torch
import torch.nn as nn


class Weaver(nn.Module):
    def __init__(self, lc):
        super().__init__()
        self.b_s = nn.Parameter(torch.zeros(lc.hidden))
        self.b_l = nn.Parameter(torch.zeros(lc.hidden))
        self.action_queries = nn.Parameter(torch.zeros(lc.n_action_queries, lc.hidden))

    def sequence(self, llm, prompt_ids, x_t, m_short=None, m_long=None, s_t=None):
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

    def forward(self, llm, prompt_ids, x_t, m_short=None, m_long=None, probs=None, s_t=None):
        """probs: see Llama.forward (training-only); s_t: the state token [1, C] or None."""
        s = self.sequence(llm, prompt_ids, x_t, m_short, m_long, s_t)
        h = llm(s, probs)
        return h[-self.action_queries.shape[0]:]
