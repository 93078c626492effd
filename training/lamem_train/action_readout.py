"""Auxiliary action readout: a training-only linear head that regresses the
normalised 16 x 7 chunk directly from Z_action (flattened, N_a x C).

Why: trained jointly from scratch, the VLM's action tokens collapse to a
near-constant vector within a few hundred iterations (Z_action's std over
steps fell to 0.05, and 0.005 at lr 1e-3, against |Z| ~ 0.7), and the DiT
then learns only the unconditional action distribution: its eps-MSE is the
same with the true, a shuffled or the null condition
(training/lab/conditioning_probe.py). The diffusion loss gives the VLM only a
weak, high-variance gradient through z; this head gives it a direct one, so
Z_action must carry the action. The head is not part of the policy: it is
never exported, and inference (eq. 9-10) is unchanged.

  loss_t = eps-MSE (eq. 10, diffusion_loss.py) + aux_weight * |W vec(Z_action) + b - a_0|^2
"""

import torch
import torch.nn as nn


class ActionReadout(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.shape = (cfg.action_expert.horizon, cfg.action_expert.action_dim)
        self.linear = nn.Linear(cfg.llm.n_action_queries * cfg.llm.hidden, self.shape[0] * self.shape[1])
        nn.init.zeros_(self.linear.weight)
        nn.init.zeros_(self.linear.bias)

    def loss(self, z_action, a0):
        pred = self.linear(z_action.reshape(-1)).reshape(self.shape)
        return torch.mean((pred - a0) ** 2)
