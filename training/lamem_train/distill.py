"""Training-only distillation toward a memory-free teacher (train.py --distill-from, --distill-weight).

A memory stage trains the shared LLM for the memory's answer, and that moves
the features control reads: the answer binds while pick_place falls from 46
to 28 of 50 (training/notebook/memory-stage-runs.md, runs 6-9), and more
rehearsal of the diffusion loss alone did not bring the grasp back. The
teacher is a frozen memory-free policy (the default checkpoint). On the steps
where memory has nothing to add (the rehearsal stream's episodes without a
decision step) the student's Z_action is pulled toward the teacher's:

  L_distill = |Z_student - Z_teacher|^2 / |Z_teacher|^2        (means over [N_a, C])

Z_action is what the action expert reads (eq. 9-10), so with the action
expert shared and frozen, matching it matches the chunk the teacher would
sample. The relative form makes the weight independent of Z's scale.

Not thread-safe (torch modules).
"""

import torch

from lamem_ref.vision import encode_image


class Teacher:
    """Owns a frozen copy of a memory-free policy; z_action() never builds a graph."""

    def __init__(self, model):
        self.model = model.eval()
        for p in self.model.parameters():
            p.requires_grad_(False)

    @torch.no_grad()
    def z_action(self, image, ids, state=None):
        """The teacher's Z_action [N_a, C] for one frame, its vaults unused (state: normalised q_t or None)."""
        m = self.model
        x = encode_image(m.vision, m.projector, image)
        s_t = m.state_projector(state)[None] if state is not None else None
        return m.weaver(m.llm, ids, x, None, None, s_t=s_t)


def loss(z_student, z_teacher):
    """Relative squared distance (a scalar with grad through z_student)."""
    return torch.mean((z_student - z_teacher) ** 2) / torch.mean(z_teacher ** 2).clamp_min(1e-8)
