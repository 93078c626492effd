"""Vision encoder: ViT backbones fused by channel concatenation (Prismatic)
and the projector, giving X_t [N_i x C] (paper Sec. 3.3). Mirrors
services/encoder/vit.h and projector.h.

Input is the already-resized uint8 RGB image [S, S, 3] (the C++ side resizes
with cv::resize INTER_LINEAR before this point, so resizing never enters
parity).
"""

import torch
import torch.nn as nn
import torch.nn.functional as F

from .nn import Block


class ViT(nn.Module):
    """DINOv2/SigLIP-style ViT. Features = output of the second-to-last block
    (Prismatic's get_intermediate_layers(n={depth-2})), class/register tokens
    dropped; no final norm."""

    def __init__(self, vc, image_size):
        super().__init__()
        self.vc = vc
        w, p = vc.width, vc.patch
        self.grid = image_size // p
        self.patch_embed = nn.Module()
        self.patch_embed.proj = nn.Conv2d(3, w, p, p)
        n_pos = self.grid * self.grid + (1 if vc.class_token else 0)
        if vc.class_token:
            self.cls_token = nn.Parameter(torch.zeros(1, 1, w))
        if vc.registers:
            self.reg_token = nn.Parameter(torch.zeros(1, vc.registers, w))
        self.pos_embed = nn.Parameter(torch.zeros(1, n_pos, w))
        self.blocks = nn.ModuleList(
            [Block(w, vc.heads, vc.mlp, affine=True, eps=1e-6, layerscale=vc.layerscale) for _ in range(vc.depth)])

    def normalize(self, img_u8):
        x = img_u8.to(torch.float32) / 255.0                          # [S, S, 3]
        mean = torch.tensor(self.vc.mean, dtype=torch.float32)
        std = torch.tensor(self.vc.std, dtype=torch.float32)
        return ((x - mean) / std).permute(2, 0, 1)                    # [3, S, S]

    def forward(self, img_u8):
        x = self.normalize(img_u8)[None]
        x = self.patch_embed.proj(x).flatten(2).transpose(1, 2)[0]     # [N, w], row-major patches
        if self.vc.class_token:
            x = torch.cat([self.cls_token[0], x], 0)
        x = x + self.pos_embed[0]
        n_prefix = 1 if self.vc.class_token else 0
        if self.vc.registers:
            # Registers sit after the class token and get no position embedding (DINOv2-reg).
            x = torch.cat([x[:n_prefix], self.reg_token[0], x[n_prefix:]], 0)
            n_prefix += self.vc.registers
        for blk in self.blocks[:-1]:                                  # second-to-last block's output
            x = blk(x)
        return x[n_prefix:]


class Projector(nn.Module):
    """Prismatic fused-GELU MLP: Linear(F,4F)-GELU-Linear(4F,C)-GELU-Linear(C,C)."""

    def __init__(self, f, c):
        super().__init__()
        self.fc1 = nn.Linear(f, 4 * f)
        self.fc2 = nn.Linear(4 * f, c)
        self.fc3 = nn.Linear(c, c)

    def forward(self, x):
        return self.fc3(F.gelu(self.fc2(F.gelu(self.fc1(x)))))


def encode_image(vision, projector, img_u8):
    """X_t = projector(concat_i ViT_i(img))."""
    feats = torch.cat([v(img_u8) for v in vision], dim=-1)
    return projector(feats)
