"""Perception targets: the true state behind an observation (demo.proto
Step.state, recorded by lamem-record) as a training-only regression target,
and the head that reads it out of the model's tokens.

Why (training/notebook/results-recipes-1-19.md, "Second recipe"): trained from scratch end to end,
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


# --- Dense targets: what is in each patch of X_t (Step.objects, Step.pixels) ---
#
# Why: a 9-value global target teaches the towers where the gripper is (about
# 6 cm error) but nothing about where the blocks and bowls are, so neither
# the towers nor the LLM can learn where the expert heads (the waypoint
# offset read from X_t or Z_action stayed at the constant predictor's error,
# training/notebook/results-recipes-1-19.md). Per patch of the g x g grid (X_t's tokens, row-major):
#   class   0 = nothing, else 1 + kind * 9 + (colour + 1): the visible object
#           whose top-face centre projects into the patch (the last one in
#           world order where two do);
#   offset  that centre's position inside the patch, each axis in [-1, 1];
#   tip     1 in the patch the fingertip projects into, with its offset.
# GoalPointer: from Z_action, the patch of the object the expert heads for (a
# pointer over X_t's tokens) -- the grounding of the instruction. That object
# is the one whose footprint centre is nearest the waypoint horizontally,
# within GOAL_RADIUS, leaving out the one in the gripper while holding; with
# none (a free-space waypoint) the patch the waypoint itself projects into.
# Not the waypoint's own pixel in general: the expert travels 13 cm above the
# table, and that point projects a patch or two above the object, onto a patch
# whose token need not know what is below it (a first try with the waypoint's
# pixel learned to point at the fingertip and no better than chance elsewhere).

N_KINDS, N_COLOURS = 6, 8
GOAL_RADIUS = 0.03  # m
N_CLASSES = 1 + N_KINDS * (N_COLOURS + 1)


def _cell(uv, image_size, grid):
    """uv [..., 2] pixels -> (patch index [...] long, offset [..., 2] in [-1, 1])."""
    cell = image_size / grid
    c = (uv / cell).clamp(0, grid - 1e-4)
    ij = c.floor()
    return (ij[..., 1] * grid + ij[..., 0]).long(), 2 * (c - ij) - 1


def goal_pixels(objects, pixels, states):
    """[T, 2]: the pixel of the object the expert heads for (see above)."""
    d = (objects[..., 4:6] - states[:, None, 5:7]).norm(dim=-1)                     # to the waypoint
    d = d.masked_fill((objects[..., 8] > 0.5) | (objects[..., 7] < 0.5), float("inf"))  # held, or hidden
    best = d.argmin(-1)
    rows = torch.arange(len(objects))
    near = d[rows, best] < GOAL_RADIUS
    return torch.where(near[:, None], objects[rows, best, 2:4], pixels[:, 2:4])


def patch_targets(objects, pixels, image_size, grid, states=None):
    """objects [T, n, 9], pixels [T, 4], states [T, 9] (Step.state) -> dict of
    per-step dense targets: cls [T, g*g] long, off [T, g*g, 2], has [T, g*g]
    bool, tip [T] long (patch), tip_off [T, 2], goal [T] long (the patch of
    the object the expert heads for; without states, the waypoint's)."""
    t, n = objects.shape[:2]
    p = grid * grid
    cls = torch.zeros(t, p, dtype=torch.long)
    off = torch.zeros(t, p, 2)
    idx, o = _cell(objects[..., 2:4], image_size, grid)
    label = 1 + objects[..., 0].long() * (N_COLOURS + 1) + (objects[..., 1].long() + 1)
    rows = torch.arange(t)
    for k in range(n):  # world order: a later object wins a shared patch
        vis = objects[:, k, 7] > 0.5
        cls[rows[vis], idx[vis, k]] = label[vis, k]
        off[rows[vis], idx[vis, k]] = o[vis, k]
    tip, tip_off = _cell(pixels[:, 0:2], image_size, grid)
    goal, _ = _cell(pixels[:, 2:4] if states is None else goal_pixels(objects, pixels, states), image_size, grid)
    return dict(cls=cls, off=off, has=cls > 0, tip=tip, tip_off=tip_off, goal=goal)


class PatchReadout(nn.Module):
    """Per-token MLP over X_t [.., P, C] -> class logits, object offset, tip logit, tip offset."""

    def __init__(self, dim, hidden=256):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(dim, hidden), nn.GELU(), nn.Linear(hidden, N_CLASSES + 5))

    def forward(self, x):
        y = self.net(x)
        return y[..., :N_CLASSES], y[..., N_CLASSES:N_CLASSES + 2], y[..., N_CLASSES + 2], y[..., N_CLASSES + 3:]

    def loss(self, x, tg):
        """x [B, P, C]; tg: patch_targets rows for the batch."""
        cls, off, tip, tip_off = self(x)
        b = torch.arange(x.shape[0])
        has = tg["has"].float()
        l_cls = nn.functional.cross_entropy(cls.reshape(-1, N_CLASSES), tg["cls"].reshape(-1))
        l_off = (((off - tg["off"]) ** 2).sum(-1) * has).sum() / has.sum().clamp(min=1)
        l_tip = nn.functional.cross_entropy(tip, tg["tip"])  # one patch of P holds the fingertip
        l_tip_off = ((tip_off[b, tg["tip"]] - tg["tip_off"]) ** 2).sum(-1).mean()
        return l_cls + l_off + l_tip + l_tip_off


class GoalPointer(nn.Module):
    """Which of X_t's tokens the waypoint projects into, pointed at from
    mean(Z_action): logits_p = (W_q z) . (W_k x_p) / sqrt(d)."""

    def __init__(self, dim, d=64):
        super().__init__()
        self.q = nn.Linear(dim, d)
        self.k = nn.Linear(dim, d)
        self.scale = d ** -0.5

    def forward(self, z, x):
        """z [B, N_a, C], x [B, P, C] -> logits [B, P]."""
        return torch.einsum("bd,bpd->bp", self.q(z.mean(-2)), self.k(x)) * self.scale

    def loss(self, z, x, goal):
        return nn.functional.cross_entropy(self(z, x), goal)


@torch.no_grad()
def patch_report(x, tg, readout, cell_px, z=None, pointer=None):
    """Held-out dense errors: class accuracy on occupied and on empty
    patches, object and fingertip position error inside the right patch in
    pixels (cell_px: a patch's width), fingertip patch accuracy, and (with z)
    the goal pointer's accuracy (chance: about 1/64)."""
    cls, off, tip, tip_off = readout(x)
    has = tg["has"]
    b = torch.arange(x.shape[0])
    out = dict(patch_class_acc=float((cls.argmax(-1) == tg["cls"])[has].float().mean()),
               empty_patch_acc=float((cls.argmax(-1) == 0)[~has].float().mean()),
               object_offset_err_px=float(((off - tg["off"]).norm(dim=-1))[has].mean()) * cell_px / 2,
               tip_patch_acc=float((tip.argmax(-1) == tg["tip"]).float().mean()),
               tip_offset_err_px=float((tip_off[b, tg["tip"]] - tg["tip_off"]).norm(dim=-1).mean()) * cell_px / 2)
    if z is not None:
        out["goal_patch_acc"] = float((pointer(z, x).argmax(-1) == tg["goal"]).float().mean())
    return out
