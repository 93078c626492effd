"""An exponential moving average of a model's trained weights (train.py
--ema): the weights a run exports when it keeps one.

Why: the memory stage takes one optimizer step per window, a few hundred in
a run, at a learning rate that keeps the weights moving; the last live
weights are one noisy point of that walk. Diffusion Policy and ACT export an
EMA; train_policy.py keeps one too.

Decay at iteration i is min(decay, (1 + i) / (10 + i)), so that early
averages are not dominated by the initial weights. Not thread-safe.
"""

import contextlib

import torch


class WeightAverage:
    def __init__(self, model, decay):
        if not 0.0 < decay < 1.0:
            raise ValueError(f"--ema {decay}: must be in (0, 1)")
        self.decay = decay
        self.params = {n: p for n, p in model.named_parameters() if p.requires_grad}
        self.avg = {n: p.detach().clone() for n, p in self.params.items()}

    @torch.no_grad()
    def update(self, it):
        d = min(self.decay, (1 + it) / (10 + it))
        for n, p in self.params.items():
            self.avg[n].mul_(d).add_(p.detach(), alpha=1 - d)

    def state(self):
        return {n: v.clone() for n, v in self.avg.items()}

    def load(self, state):
        if set(state) != set(self.avg):
            raise ValueError(f"the saved EMA holds {len(state)} tensors, this run trains {len(self.avg)}")
        self.avg = {n: v.clone() for n, v in state.items()}

    @contextlib.contextmanager
    @torch.no_grad()
    def applied(self):
        """The averaged weights in the model for the block's duration; the live ones after."""
        live = {n: p.detach().clone() for n, p in self.params.items()}
        for n, p in self.params.items():
            p.copy_(self.avg[n])
        try:
            yield
        finally:
            for n, p in self.params.items():
                p.copy_(live[n])
