"""The robot's state and the declared action space, on the training side.

observation state q_t: what the robot reports with every observation
(services/robot/environment.h State(); the tabletop: fingertip x, y, z and the
finger spacing, metres). Recorded as Step.observation_state; for files recorded
before that field existed it is rebuilt from Step.state and Step.objects with
the same rule as services/tabletop/world.h (GripperWidth).

Action rows of a chunk, declared by config "action_space.representation":
  delta     [dx, dy, dz, droll, dpitch, dyaw, gripper] as demonstrated;
  absolute  [x, y, z, roll, pitch, yaw, gripper]: the fingertip target after
            each step, x_{t+k} = clamp_ws(x_{t+k-1} + clamp(d_{t+k})), from the
            recorded fingertip and the chunk's deltas (the kinematics' own rule:
            +-5 cm per axis, then the workspace). The robot client converts a
            target back to a delta at execution time with its current state.
The rotation dimensions are 0 in both: the tabletop keeps the gripper
vertical, so nothing is learned for them.
"""

import numpy as np
import torch

TABLETOP_STATE = dict(names=["ee_x", "ee_y", "ee_z", "gripper_width"], units=["m", "m", "m", "m"])
ABSOLUTE = dict(representation="absolute", names=["x", "y", "z", "roll", "pitch", "yaw", "gripper"],
                units=["m", "m", "m", "rad", "rad", "rad", "open"])
DELTA = dict(representation="delta", names=["dx", "dy", "dz", "droll", "dpitch", "dyaw", "gripper"],
             units=["m", "m", "m", "rad", "rad", "rad", "open"])

# services/tabletop/kinematics.h and world.h
MAX_DELTA = 0.05
WORKSPACE_LO = torch.tensor([-0.3, -0.3, 0.0])
WORKSPACE_HI = torch.tensor([0.3, 0.3, 0.35])
OPEN_HALF, CLOSED_HALF, PAD_HALF = 0.028, 0.012, 0.004
SIZE = {0: 0.04, 3: 0.065, 5: 0.035}  # block, cup, ball: the graspable kinds (world.h MakeObject)


def gripper_width(open_, held_size):
    """Finger spacing (m): open, closed on nothing, closed on an object of held_size."""
    if open_:
        return 2 * OPEN_HALF
    if held_size > 0:
        return 2 * min(max(0.5 * held_size + PAD_HALF, CLOSED_HALF), OPEN_HALF)
    return 2 * CLOSED_HALF


def rebuild_state(states, objects):
    """[T, 4] observation states from Step.state [T, 9] and Step.objects [T, n, 9]."""
    out = torch.zeros(states.shape[0], 4)
    out[:, :3] = states[:, :3]
    for t in range(states.shape[0]):
        held = 0.0
        if objects is not None:
            for o in objects[t]:
                if o[8] > 0.5:
                    held = SIZE.get(int(o[0]), 0.0)
        out[t, 3] = gripper_width(states[t, 3] > 0.5, held)
    return out


def observation_states(ep):
    """The episode's q_t [T, S]: recorded, else rebuilt."""
    if ep.obs_states is not None:
        return ep.obs_states
    if ep.states is None:
        raise ValueError(f"episode {ep.task}/{ep.seed}: no Step.observation_state and no Step.state to rebuild it")
    return rebuild_state(ep.states, ep.objects)


def convert_chunks(chunks, tips, representation):
    """chunks [T, H, 7] of deltas, tips [T, 3] the fingertip before step t ->
    [T, H, 7] rows in `representation`, rotation dims 0."""
    out = chunks.clone()
    out[..., 3:6] = 0.0
    if representation == "delta":
        return out
    if representation != "absolute":
        raise ValueError(f"unknown action representation {representation!r}")
    pos = tips.clone()
    for k in range(chunks.shape[1]):
        pos = torch.maximum(torch.minimum(pos + chunks[:, k, :3].clamp(-MAX_DELTA, MAX_DELTA), WORKSPACE_HI),
                            WORKSPACE_LO)
        out[:, k, :3] = pos
    return out


def statistics(chunks, in_intro, qs, name, representation):
    """dataset_statistics.json: the action quantiles over every chunk row of
    non-intro steps (rows are what the action expert is trained to emit), the
    state's mean / std over every step. A constant dimension (the rotations)
    gets q01 = q99 and normalises to 0."""
    rows = torch.cat([c[~i].reshape(-1, 7) for c, i in zip(chunks, in_intro)]).double().numpy()
    q = torch.cat(qs).double().numpy()
    std = np.maximum(q.std(0), 1e-3)
    return {name: {
        "action": {"q01": np.quantile(rows, 0.01, axis=0).tolist(), "q99": np.quantile(rows, 0.99, axis=0).tolist(),
                   "mean": rows.mean(0).tolist(), "std": rows.std(0).tolist(), "min": rows.min(0).tolist(),
                   "max": rows.max(0).tolist(), "mask": [True] * 6 + [False], "representation": representation},
        "state": {"mean": q.mean(0).tolist(), "std": std.tolist(), "min": q.min(0).tolist(),
                  "max": q.max(0).tolist()},
        "num_transitions": int(sum(int((~i).sum()) for i in in_intro)), "num_episodes": len(chunks)}}


class StateNormalizer:
    def __init__(self, stats):
        s = next(iter(stats.values()))["state"]
        self.mean = torch.tensor(s["mean"], dtype=torch.float32)
        self.std = torch.tensor(s["std"], dtype=torch.float32)

    def __call__(self, q):
        return (q - self.mean) / self.std
