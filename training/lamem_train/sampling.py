"""DDIM sampling of a chunk for the PyTorch evaluator, including the two
Table-4 ablations' extra DiT tokens. With extra=None this is exactly
lamem_ref.action_expert.ddim_sample (same seeded noise, steps, CFG; tested),
which the C++ action expert matches. The null condition of CFG carries no
memory tokens either."""

from lamem_ref.ablations import dit_forward
from lamem_ref.action_expert import ddim_sample


def sample_chunk(dit, z, extra, seed, cfg_scale):
    return ddim_sample(dit, z, seed, cfg_scale, eps_fn=lambda x, t: dit_forward(dit, x, t, z, extra))
