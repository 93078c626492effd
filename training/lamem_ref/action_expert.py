"""Diffusion action expert (CogACT-style DiT conditioned by in-sequence
tokens; paper eq. 10) and its DDIM sampler. Mirrors services/action_expert/.

Sequence: [Linear(C,H)(Z_action) + t_emb (N_a tokens); Linear(7,H)(a_n) (horizon
tokens)] + positional_embedding -> pre-LN blocks (LayerNorm without affine,
eps 1e-6, qkv bias, GELU-tanh MLP x4) -> final LN + Linear(H,7); the last
`horizon` rows are the predicted noise eps.
"""

import math

import torch
import torch.nn as nn
import torch.nn.functional as F

from .nn import Block
from .prng import gaussian_tensor


def timestep_embedding(t, dim=256, max_period=10000):
    """GLIDE/DiT sinusoidal embedding [cos | sin] in float32."""
    half = dim // 2
    freqs = torch.exp(-math.log(max_period) * torch.arange(0, half, dtype=torch.float32) / half)
    args = torch.tensor([float(t)], dtype=torch.float32)[:, None] * freqs[None]
    return torch.cat([torch.cos(args), torch.sin(args)], dim=-1)[0]


class DiT(nn.Module):
    def __init__(self, ac, c, n_a):
        super().__init__()
        h = ac.hidden
        self.ac = ac
        self.x_embedder = nn.Module()
        self.x_embedder.linear = nn.Linear(ac.action_dim, h)
        self.t_embedder = nn.Module()
        self.t_embedder.mlp = nn.Sequential(nn.Linear(256, h), nn.SiLU(), nn.Linear(h, h))
        self.z_embedder = nn.Module()
        self.z_embedder.linear = nn.Linear(c, h)
        self.z_embedder.uncondition = nn.Parameter(torch.zeros(n_a, c))  # learned null condition (CFG)
        self.positional_embedding = nn.Parameter(torch.zeros(n_a + ac.horizon, h))
        self.blocks = nn.ModuleList(
            [Block(h, ac.heads, 4 * h, affine=False, eps=1e-6, tanh_gelu=True) for _ in range(ac.depth)])
        self.final_layer = nn.Module()
        self.final_layer.norm_final = nn.LayerNorm(h, eps=1e-6, elementwise_affine=False)
        self.final_layer.linear = nn.Linear(h, ac.action_dim)

    def forward(self, x, t, z):
        """x: noisy actions [horizon, 7]; t: int timestep; z: Z_action [N_a, C] -> eps [horizon, 7]."""
        temb = self.t_embedder.mlp(timestep_embedding(t))
        prefix = self.z_embedder.linear(z) + temb
        s = torch.cat([prefix, self.x_embedder.linear(x)], 0) + self.positional_embedding
        for blk in self.blocks:
            s = blk(s)
        out = self.final_layer.linear(self.final_layer.norm_final(s))
        return out[-self.ac.horizon:]


def alphas_cumprod(train_steps):
    """squaredcos_cap_v2 (Nichol & Dhariwal 2021) in float64: beta_i =
    min(1 - abar((i+1)/T) / abar(i/T), 0.999), abar(s) = cos((s+0.008)/1.008 * pi/2)^2."""
    f = lambda s: math.cos((s + 0.008) / 1.008 * math.pi / 2) ** 2
    out, prod = [], 1.0
    for i in range(train_steps):
        beta = min(1 - f((i + 1) / train_steps) / f(i / train_steps), 0.999)
        prod *= 1.0 - beta
        out.append(prod)
    return out


def ddim_timesteps(train_steps, inference_steps):
    """Evenly spaced, descending: 100/10 -> 90, 80, ..., 0."""
    stride = train_steps // inference_steps
    return list(range(0, train_steps, stride))[::-1]


@torch.no_grad()
def ddim_sample(dit, z, seed, cfg_scale=1.0, eps_fn=None):
    """Deterministic DDIM (eta = 0) from seeded noise. With cfg_scale != 1 the
    noise estimate is uncond + s * (cond - uncond), uncond using the learned
    null condition. eps_fn(x, t) replaces the conditional estimate dit(x, t, z)
    (the Table-4 ablations' extra DiT tokens, lamem_train/sampling.py)."""
    ac = dit.ac
    ab = alphas_cumprod(ac.train_steps)
    steps = ddim_timesteps(ac.train_steps, ac.inference_steps)
    x = gaussian_tensor(seed, (ac.horizon, ac.action_dim))
    for i, t in enumerate(steps):
        eps = dit(x, t, z) if eps_fn is None else eps_fn(x, t)
        if cfg_scale != 1.0:
            eps_u = dit(x, t, dit.z_embedder.uncondition)
            eps = eps_u + cfg_scale * (eps - eps_u)
        a_t = ab[t]
        a_prev = ab[steps[i + 1]] if i + 1 < len(steps) else 1.0
        x0 = (x - math.sqrt(1.0 - a_t) * eps) * (1.0 / math.sqrt(a_t))
        x = x0 * math.sqrt(a_prev) + eps * math.sqrt(1.0 - a_prev)
    return x


def unnormalize(x, q01, q99, mask):
    """CogACT/OpenVLA: clip to [-1, 1], gripper (last dim) binarised at 0.5,
    a = 0.5 (x + 1)(q99 - q01) + q01 where mask, else x."""
    x = x.clamp(-1, 1).clone()
    x[:, -1] = (x[:, -1] >= 0.5).to(x.dtype)
    q01, q99 = torch.tensor(q01), torch.tensor(q99)
    m = torch.tensor(mask, dtype=torch.bool)
    return torch.where(m, 0.5 * (x + 1) * (q99 - q01) + q01, x)
