"""SMOKE-TEST DATA ONLY: a tiny generator of synthetic episodes in the same
in-memory form as recorded demonstrations (data.Episode), so the training
pipeline can be tested without the tabletop recorder. It is not a benchmark
and no reported result comes from it.

Task: a grey table with a red block; during the first `cue_steps` steps
(the "intro", arm frozen) a green marker shows one of four corners, then it
disappears. The expert moves the block toward that corner by 0.03 per step
(action dims 0-1; dims 2-5 zero), gripper (dim 6) closed = 0 while moving
and open = 1 once at the corner. After the intro the image no longer shows
the goal, so only memory can tell it -- the memory variants should win.
"""

import random

import torch

from .episode import Episode

CORNERS = ((0.1, 0.1), (0.9, 0.1), (0.1, 0.9), (0.9, 0.9))
SPEED = 0.03


def _render(size, block, marker):
    img = torch.full((size, size, 3), 120, dtype=torch.uint8)
    s = max(2, size // 10)

    def paint(pos, rgb):
        x = int(pos[0] * (size - s))
        y = int(pos[1] * (size - s))
        img[y:y + s, x:x + s] = torch.tensor(rgb, dtype=torch.uint8)

    if marker is not None:
        paint(marker, (40, 200, 60))
    paint(block, (210, 40, 40))
    return img


def make_episode(rng, size, steps=24, cue_steps=3, horizon=16):
    goal = rng.choice(CORNERS)
    block = [rng.uniform(0.35, 0.65), rng.uniform(0.35, 0.65)]
    images, actions, intro, states, objects, pixels = [], [], [], [], [], []
    s = max(2, size // 10)
    centre = lambda pos: [pos[0] * (size - s) + s / 2, pos[1] * (size - s) + s / 2]  # _render's square
    for t in range(steps):
        in_intro = t < cue_steps
        # Step.state layout (perception.py); the block stands in for the fingertip.
        was_open = 1.0 if t == 0 else float(actions[-1][6])
        states.append(torch.tensor([block[0], block[1], 0.0, was_open, 1.0 - was_open, goal[0], goal[1], 0.0,
                                    1.0 if in_intro else 0.0]))
        images.append(_render(size, block, goal if in_intro else None))
        # Step.objects / Step.pixels layout (perception.py): the block (a kBlock of palette colour 0).
        objects.append(torch.tensor([[0.0, 0.0] + centre(block) + [block[0], block[1], 0.04, 1.0, 0.0]]))
        pixels.append(torch.tensor(centre(block) + centre(goal)))
        a = torch.zeros(7)
        if not in_intro:
            d = [goal[0] - block[0], goal[1] - block[1]]
            moving = abs(d[0]) > 1e-6 or abs(d[1]) > 1e-6
            for i in range(2):
                a[i] = max(-SPEED, min(SPEED, d[i]))
                block[i] += float(a[i])
            a[6] = 0.0 if moving else 1.0
        else:
            a[6] = 1.0
        actions.append(a)
        intro.append(in_intro)
    acts = torch.stack(actions)
    rest = torch.zeros(7)
    rest[6] = 1.0
    chunks = torch.stack([torch.stack([acts[t + k] if t + k < steps else rest for k in range(horizon)])
                          for t in range(steps)])
    return Episode(task="synthetic_corner_cue", instruction="move the red block to the corner you were shown",
                   images=torch.stack(images), chunks=chunks, actions=acts,
                   in_intro=torch.tensor(intro), seed=0, states=torch.stack(states),
                   objects=torch.stack(objects), pixels=torch.stack(pixels))


def make_episodes(n, size, seed=0, steps=24):
    rng = random.Random(seed)
    return [make_episode(rng, size, steps) for _ in range(n)]
