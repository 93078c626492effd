"""An episode in memory: what the trainers read from recorded demonstrations
(data.py) or from the smoke-test generator (synthetic_episodes.py).
"""

from dataclasses import dataclass

import torch


@dataclass
class Episode:
    task: str
    instruction: str
    images: torch.Tensor      # uint8 [T, S, S, 3]
    chunks: torch.Tensor      # float32 [T, H, 7], raw actions t..t+H-1
    actions: torch.Tensor     # float32 [T, 7], the executed actions
    in_intro: torch.Tensor    # bool [T]
    seed: int = 0
    states: torch.Tensor = None  # float32 [T, 9]: Step.state (perception.py), None if not recorded
    objects: torch.Tensor = None  # float32 [T, n, 9]: Step.objects (perception.py), None if not recorded
    pixels: torch.Tensor = None   # float32 [T, 4]: Step.pixels, None if not recorded
    obs_states: torch.Tensor = None  # float32 [T, S]: Step.observation_state (what the robot reports), None if not recorded

    def __len__(self):
        return self.images.shape[0]
