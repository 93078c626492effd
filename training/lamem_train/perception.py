"""Perception targets: the true state behind an observation (demo.proto
Step.state, recorded by lamem-record) as a training-only regression target,
and the head that reads it out of the model's tokens.

Why (docs/RESULTS.md, "Second recipe"): trained from scratch end to end,
the towers barely learn the expert's chunk from a frame within the CPU
budget (pretrain.py --target chunk: 5 % below the constant predictor on the
translations after 8 minutes), so Z_action collapsed and the DiT learned
the unconditional action distribution. Real VLAs start from pretrained
vision towers (Prismatic: DINOv2 + SigLIP). Here the stand-in is a dense,
low-variance target the renderer knows exactly: where the fingertip is,
whether the gripper is open or holding, and where the expert is heading.
The heads are never exported; inference (eq. 9-10) is unchanged.

Target vector (9 values, each O(1)):
  fingertip x, y, z / 0.15 m;  open, held as -1/+1;
  (waypoint - fingertip) x, y, z / 0.10 m, clipped to +-2;  waypoint open -1/+1.
"""

import torch
import torch.nn as nn

STATE_DIM = 9
NAMES = ("tip_x", "tip_y", "tip_z", "open", "held", "to_wp_x", "to_wp_y", "to_wp_z", "wp_open")


def targets(state):
    """state: [..., 9] raw Step.state -> [..., 9] normalised targets."""
    tip = state[..., 0:3] / 0.15
    flags = 2 * state[..., 3:5] - 1
    to_wp = ((state[..., 5:8] - state[..., 0:3]) / 0.10).clamp(-2, 2)
    wp_open = 2 * state[..., 8:9] - 1
    return torch.cat([tip, flags, to_wp, wp_open], -1)


class StateReadout(nn.Module):
    """Token-wise MLP over a token set [N, C] (X_t, or Z_action), then max-
    and mean-pooling over tokens and an MLP to the 9 targets. Max-pooling
    matters: the gripper covers 1-3 of X_t's 64 patches, and a mean (or a
    near-uniform attention pool at init) dilutes it 64-fold; with mean
    pooling alone the towers had learned nothing after 300 iterations."""

    def __init__(self, dim, hidden=256, out=STATE_DIM):
        super().__init__()
        self.token = nn.Sequential(nn.Linear(dim, hidden), nn.GELU())
        self.mlp = nn.Sequential(nn.Linear(2 * hidden, hidden), nn.GELU(), nn.Linear(hidden, out))

    def forward(self, tokens):
        """tokens: [N, C] or [B, N, C] -> [9] or [B, 9]."""
        h = self.token(tokens)
        return self.mlp(torch.cat([h.max(dim=-2).values, h.mean(dim=-2)], -1))

    def loss(self, tokens, target):
        return torch.mean((self(tokens) - target) ** 2)


@torch.no_grad()
def report(pred, target):
    """Human-sized errors: fingertip and waypoint-offset error in cm, flag accuracies."""
    tip_cm = ((pred[:, 0:3] - target[:, 0:3]) * 15).norm(dim=-1).mean()
    wp_cm = ((pred[:, 5:8] - target[:, 5:8]) * 10).norm(dim=-1).mean()
    acc = lambda i: float(((pred[:, i] > 0) == (target[:, i] > 0)).float().mean())
    return dict(tip_err_cm=float(tip_cm), to_waypoint_err_cm=float(wp_cm), open_acc=acc(3), held_acc=acc(4),
                wp_open_acc=acc(8), mse=float(((pred - target) ** 2).mean()))
