"""DDIM sampling of a chunk for the PyTorch evaluator, including the two
Table-4 ablations' extra DiT tokens. With extra=None this is exactly
lamem_ref.action_expert.ddim_sample (same seeded noise, steps, CFG; tested),
which the C++ action expert matches."""

import math

import torch

from lamem_ref.ablations import dit_forward
from lamem_ref.action_expert import alphas_cumprod, ddim_timesteps
from lamem_ref.prng import gaussian_tensor


@torch.no_grad()
def sample_chunk(dit, z, extra, seed, cfg_scale):
    ac = dit.ac
    ab = alphas_cumprod(ac.train_steps)
    steps = ddim_timesteps(ac.train_steps, ac.inference_steps)
    x = gaussian_tensor(seed, (ac.horizon, ac.action_dim))
    for i, t in enumerate(steps):
        eps = dit_forward(dit, x, t, z, extra)
        if cfg_scale != 1.0:
            eps_u = dit(x, t, dit.z_embedder.uncondition)  # null condition: no memory tokens either
            eps = eps_u + cfg_scale * (eps - eps_u)
        a_t = ab[t]
        a_prev = ab[steps[i + 1]] if i + 1 < len(steps) else 1.0
        x0 = (x - math.sqrt(1.0 - a_t) * eps) * (1.0 / math.sqrt(a_t))
        x = x0 * math.sqrt(a_prev) + eps * math.sqrt(1.0 - a_prev)
    return x
