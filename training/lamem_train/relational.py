"""Relational targets: where the goal is relative to the fingertip, read out
of Z_action (training-only; inference, eq. 9-10, is unchanged).

Why (training/notebook/results-recipes-1-19.md, "Third recipe"): after stage 1b the GoalPointer finds
the goal object's patch from Z_action, yet a readout of the waypoint offset
from Z_action stays near the constant predictor. The pointer computes its
own attention over X_t (keys from X_t), so Z_action only has to say *what*
the goal looks like, never *where* it is; the action expert, which sees
Z_action alone, needs the where. Three terms ask the weaver's LLM to carry
it, each a piece of the circuit "find the goal, find the fingertip, subtract":

  position   each X_t token regresses its own patch centre (u, v) in
             [-1, 1]: positions become linearly readable from the values the
             LLM attends to (the ViTs have position tables, but nothing made
             their output keep them).
  attention  in the LLM's last layer, from every action query, head 0 is
             trained to attend to the goal's patch and head 1 to the
             fingertip's: -log of the attention mass on that patch. The
             heads' outputs then hold the two patches' values, so their
             positions reach Z_action through o_proj.
  offset     a linear map of Z_action (all N_a tokens) regresses the goal and
             fingertip pixels and their difference, each axis / image size in
             [-1, 1].

The goal is perception.goal_pixels (the object the expert heads for, else the
waypoint's own pixel).
"""

import torch
import torch.nn as nn

from . import perception

GOAL_HEAD, TIP_HEAD = 0, 1
# The position term's weight inside the relational loss. Its per-token error
# is small in absolute terms (0.9 patches is 0.05 of squared [-1, 1] units)
# next to the attention term's O(1) nats, and at weight 1 it left X_t's own
# position at 0.9 patches after 500 iterations (training/notebook/results-recipes-1-19.md, "Fourth
# recipe"): positions the LLM can copy must be far sharper than that.
POSITION_WEIGHT = 10.0


def uv_targets(objects, pixels, states, image_size):
    """[T, 6]: goal uv, fingertip uv, goal - fingertip, each 2 * px / S - 1
    (the difference as 2 * dpx / S)."""
    goal = perception.goal_pixels(objects, pixels, states) * (2.0 / image_size) - 1
    tip = pixels[:, 0:2] * (2.0 / image_size) - 1
    return torch.cat([goal, tip, goal - tip], -1)


def patch_centres(grid):
    """[g*g, 2]: each patch's centre (u, v) in [-1, 1], row-major like X_t."""
    c = (torch.arange(grid, dtype=torch.float32) + 0.5) * (2.0 / grid) - 1
    v, u = torch.meshgrid(c, c, indexing="ij")
    return torch.stack([u.reshape(-1), v.reshape(-1)], -1)


class Relational(nn.Module):
    """The position head on X_t and the offset head on Z_action."""

    def __init__(self, dim, n_a, grid):
        super().__init__()
        self.position = nn.Linear(dim, 2)
        self.offset = nn.Linear(n_a * dim, 6)
        self.register_buffer("centres", patch_centres(grid), persistent=False)

    def read(self, z):
        """z [B, N_a, C] -> [B, 6] (uv_targets layout)."""
        return self.offset(z.reshape(z.shape[0], -1))

    def loss(self, x, z, attn, x_start, uv, goal, tip):
        """x [B, P, C] X_t; z [B, N_a, C]; attn [B, heads, N_a, T] the last
        LLM layer's attention rows of the action queries; x_start: X_t's first
        index in the sequence; uv [B, 6] uv_targets; goal, tip [B] patches."""
        b = torch.arange(x.shape[0])
        l_pos = ((self.position(x) - self.centres) ** 2).sum(-1).mean()
        mass = lambda head, patch: attn[b, head, :, x_start + patch].clamp(min=1e-6).log().mean()
        l_attn = -(mass(GOAL_HEAD, goal) + mass(TIP_HEAD, tip))
        l_off = ((self.read(z) - uv) ** 2).sum(-1).mean()
        return POSITION_WEIGHT * l_pos + l_attn + l_off


@torch.no_grad()
def report(x, z, attn, x_start, uv, goal, tip, head, image_size):
    """Held-out: goal-minus-fingertip error in pixels from Z_action (and the
    constant 0's), fingertip and goal error in pixels, X_t's own-position
    error in patches, and how often heads 0 / 1 put their largest attention
    (over X_t) on the goal / fingertip patch."""
    px = image_size / 2.0
    pred = head.read(z)
    n_p = x.shape[1]
    on_x = attn[:, :, :, x_start:x_start + n_p].mean(2)  # [B, heads, P], mean over the queries
    grid = int(round(n_p ** 0.5))
    return dict(offset_err_px=float((pred[:, 4:6] - uv[:, 4:6]).norm(dim=-1).mean()) * px,
                offset_zero_err_px=float(uv[:, 4:6].norm(dim=-1).mean()) * px,
                goal_err_px=float((pred[:, 0:2] - uv[:, 0:2]).norm(dim=-1).mean()) * px,
                tip_err_px=float((pred[:, 2:4] - uv[:, 2:4]).norm(dim=-1).mean()) * px,
                own_position_err_patches=float((head.position(x) - head.centres).norm(dim=-1).mean()) * grid / 2,
                goal_head_acc=float((on_x[:, GOAL_HEAD].argmax(-1) == goal).float().mean()),
                tip_head_acc=float((on_x[:, TIP_HEAD].argmax(-1) == tip).float().mean()))
