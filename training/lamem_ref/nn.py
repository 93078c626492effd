"""Shared layers of the reference, mirroring common/nn/ in C++."""

import math

import torch
import torch.nn as nn
import torch.nn.functional as F


class Attention(nn.Module):
    """timm-style self-attention (fused qkv, proj); mask: bool [T, T], True = may attend."""

    def __init__(self, dim, heads, qkv_bias=True):
        super().__init__()
        self.heads = heads
        self.qkv = nn.Linear(dim, 3 * dim, bias=qkv_bias)
        self.proj = nn.Linear(dim, dim)

    def forward(self, x, mask=None):
        t, c = x.shape
        d = c // self.heads
        q, k, v = self.qkv(x).reshape(t, 3, self.heads, d).permute(1, 2, 0, 3)
        s = (q @ k.transpose(1, 2)) * (1.0 / math.sqrt(d))
        if mask is not None:
            s = s.masked_fill(~mask, float("-inf"))
        a = torch.softmax(s, -1) @ v
        return self.proj(a.transpose(0, 1).reshape(t, c))


class Mlp(nn.Module):
    def __init__(self, dim, hidden, tanh_gelu=False):
        super().__init__()
        self.fc1 = nn.Linear(dim, hidden)
        self.fc2 = nn.Linear(hidden, dim)
        self.approx = "tanh" if tanh_gelu else "none"

    def forward(self, x):
        return self.fc2(F.gelu(self.fc1(x), approximate=self.approx))


class LayerScale(nn.Module):
    def __init__(self, dim):
        super().__init__()
        self.gamma = nn.Parameter(torch.full((dim,), 1e-1))

    def forward(self, x):
        return x * self.gamma


class Block(nn.Module):
    """Pre-LN block = lamem::nn::TransformerBlock."""

    def __init__(self, dim, heads, mlp_hidden, affine=True, eps=1e-6, tanh_gelu=False, layerscale=False):
        super().__init__()
        self.norm1 = nn.LayerNorm(dim, eps=eps, elementwise_affine=affine)
        self.attn = Attention(dim, heads)
        self.norm2 = nn.LayerNorm(dim, eps=eps, elementwise_affine=affine)
        self.mlp = Mlp(dim, mlp_hidden, tanh_gelu)
        self.layerscale = layerscale
        if layerscale:
            self.ls1 = LayerScale(dim)
            self.ls2 = LayerScale(dim)

    def forward(self, x, mask=None):
        a = self.attn(self.norm1(x), mask)
        x = x + (self.ls1(a) if self.layerscale else a)
        m = self.mlp(self.norm2(x))
        return x + (self.ls2(m) if self.layerscale else m)


class RMSNorm(nn.Module):
    def __init__(self, dim, eps):
        super().__init__()
        self.weight = nn.Parameter(torch.ones(dim))
        self.eps = eps

    def forward(self, x):
        v = x.pow(2).mean(-1, keepdim=True)
        return self.weight * (x * torch.rsqrt(v + self.eps))


def rope_cos_sin(head_dim, theta, positions):
    """HF LLaMA convention: inv_freq_i = 1 / theta^(2i/d), pairs (i, i + d/2)."""
    inv_freq = 1.0 / (theta ** (torch.arange(0, head_dim, 2, dtype=torch.float32) / head_dim))
    ang = positions.to(torch.float32)[:, None] * inv_freq[None, :]
    return torch.cos(ang), torch.sin(ang)


def apply_rope(x, cos, sin):
    """x: [heads, T, d]."""
    h = x.shape[-1] // 2
    x1, x2 = x[..., :h], x[..., h:]
    return torch.cat([x1 * cos - x2 * sin, x2 * cos + x1 * sin], dim=-1)
