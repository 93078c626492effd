"""The action expert's training objective (paper eq. 10; CogACT): epsilon-
prediction MSE on the normalised 16 x 7 chunk, with CogACT's repeated
diffusion steps -- the same condition (Z_action, and for the ablations the
extra memory tokens) is used for R independent (timestep, noise) draws per
chunk, which gives the cheap DiT R samples per expensive VLM forward.

For each draw: n ~ U{0..T-1}, eps ~ N(0, I),
a_n = sqrt(abar_n) a_0 + sqrt(1 - abar_n) eps, loss = |eps - DiT(a_n, n, c)|^2.
With probability p_uncond a draw's condition is replaced by the learned null
condition z_embedder.uncondition (and no extra tokens): classifier-free
guidance at inference (cfg_scale) needs it.
"""

import torch

from lamem_ref.ablations import dit_forward


def diffusion_loss(dit, abar, a0, z, extra, gen, repeats=4, p_uncond=0.1):
    """a0: [H, 7] normalised chunk; z: Z_action [N_a, C]; extra: [n, hidden]
    or None; abar: float32 tensor [T]; gen: torch.Generator. Returns the mean
    MSE over the R draws (a scalar with grad)."""
    total = 0.0
    t_max = abar.shape[0]
    for _ in range(repeats):
        n = int(torch.randint(t_max, (1,), generator=gen))
        eps = torch.randn(a0.shape, generator=gen)
        a_n = abar[n].sqrt() * a0 + (1 - abar[n]).sqrt() * eps
        if float(torch.rand((), generator=gen)) < p_uncond:
            pred = dit(a_n, n, dit.z_embedder.uncondition)
        else:
            pred = dit_forward(dit, a_n, n, z, extra)
        total = total + torch.mean((pred - eps) ** 2)
    return total / repeats
