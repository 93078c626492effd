"""Training data: expert demonstrations as Episodes, their action
statistics (dataset_statistics.json) and the normalisation of chunks.

Sources (load_episodes(spec, image_size)):
  * a recorded demonstration file or a directory of them (docs/DATA.md,
    services/tabletop/ recorder; read with lamem_train/demos.py);
  * "synthetic:N" -- N episodes of the smoke-test generator
    (synthetic_episodes.py; tests only).

Normalisation matches the action expert's un-normalisation (MODEL.md,
"Un-normalisation"): where mask, a_norm = clip(2 (a - q01) / (q99 - q01) - 1,
-1, 1) (0 where q99 == q01); the gripper (mask false) is left as is (0/1),
since inference binarises it at 0.5.
"""

import glob
import json
import os
import numpy as np
import torch
import torch.nn.functional as F

from .episode import Episode  # noqa: F401  (data.Episode, as before)


def resize_images(images, size):
    """Bilinear (half-pixel centres, no antialias: like cv::resize
    INTER_LINEAR, which the C++ encoder uses) to size x size, uint8."""
    if images.shape[1] == size and images.shape[2] == size:
        return images
    x = images.permute(0, 3, 1, 2).float()
    y = F.interpolate(x, size=(size, size), mode="bilinear", align_corners=False)
    return y.round().clamp(0, 255).to(torch.uint8).permute(0, 2, 3, 1).contiguous()


def _recorded_files(path):
    if os.path.isdir(path):
        files = sorted(glob.glob(os.path.join(path, "*.lmdemo")) + glob.glob(os.path.join(path, "*.demo")))
        if not files:
            raise FileNotFoundError(f"no demonstration files (*.lmdemo, *.demo) in {path}")
        return files
    if not os.path.exists(path):
        raise FileNotFoundError(f"data not found: {path}")
    return [path]


def _load_recorded(path):
    from . import demos as lamem_data  # docs/DATA.md
    out = []
    for f in _recorded_files(path):
        for ep in lamem_data.read_episodes(f):
            out.append(from_record(ep))
    return out


def from_record(ep):
    """A demos.read_episodes dict (fields as in demo.proto) -> Episode."""
    from . import demos as lamem_data
    steps = ep["steps"]
    if not steps:
        raise ValueError(f"episode {ep['task']}/{ep['seed']} has no steps")
    return Episode(task=ep["task"], instruction=ep["instruction"],
                   images=torch.stack([torch.from_numpy(np.array(lamem_data.decode_image(s, ep), dtype=np.uint8))
                                       for s in steps]),
                   chunks=torch.tensor(np.array([s["chunk"] for s in steps], dtype=np.float32)),
                   actions=torch.tensor(np.array([s["action"] for s in steps], dtype=np.float32)),
                   in_intro=torch.tensor([bool(s["in_intro"]) for s in steps]), seed=int(ep["seed"]),
                   states=(torch.tensor([s["state"] for s in steps], dtype=torch.float32)
                           if all(len(s.get("state", [])) == 9 for s in steps) else None),
                   obs_states=_observation_states(steps),
                   **_scene(steps))


def _observation_states(steps):
    """Step.observation_state as [T, S], or None when a step lacks it or sizes differ."""
    n = len(steps[0].get("observation_state", []))
    if n == 0 or any(len(s.get("observation_state", [])) != n for s in steps):
        return None
    return torch.tensor([s["observation_state"] for s in steps], dtype=torch.float32)


def _scene(steps):
    """Step.objects / Step.pixels as tensors, or {} when a step lacks them."""
    n = len(steps[0].get("objects", []))
    if n == 0 or n % 9 or any(len(s.get("objects", [])) != n or len(s.get("pixels", [])) != 4 for s in steps):
        return {}
    return dict(objects=torch.tensor([s["objects"] for s in steps], dtype=torch.float32).reshape(len(steps), n // 9, 9),
                pixels=torch.tensor([s["pixels"] for s in steps], dtype=torch.float32))


def load_episodes(spec, image_size, seed=0):
    if spec.startswith("synthetic:"):
        from .synthetic_episodes import make_episodes
        eps = make_episodes(int(spec.split(":", 1)[1]), image_size, seed=seed)
    else:
        eps = _load_recorded(spec)
    if not eps:
        raise ValueError(f"{spec}: no episodes")
    for e in eps:
        if e.chunks.shape[1:] != (16, 7) or e.actions.shape[1] != 7:
            raise ValueError(f"{spec}: episode {e.task}/{e.seed}: chunks must be [T, 16, 7], got "
                             f"{list(e.chunks.shape)}")
        e.images = resize_images(e.images, image_size)
    return eps


def statistics(episodes, name):
    """dataset_statistics.json content (the tabletop DatasetStatistics
    format): q01/q99 (numpy linear quantiles) of the executed actions of
    non-intro steps, mask true for the six continuous dims."""
    acts = torch.cat([e.actions[~e.in_intro] for e in episodes]).double().numpy()
    if acts.shape[0] == 0:
        raise ValueError("no non-intro steps to compute action statistics from")
    mask = [True] * 6 + [False]
    return {name: {"action": {
        "q01": np.quantile(acts, 0.01, axis=0).astype(float).tolist(),
        "q99": np.quantile(acts, 0.99, axis=0).astype(float).tolist(),
        "mean": acts.mean(0).tolist(), "std": acts.std(0).tolist(),
        "min": acts.min(0).tolist(), "max": acts.max(0).tolist(), "mask": mask},
        "num_transitions": int(acts.shape[0]), "num_episodes": len(episodes)}}


def dataset_name(spec):
    if spec.startswith("synthetic:"):
        return "synthetic_smoke"
    base = os.path.basename(os.path.normpath(spec))
    return os.path.splitext(base)[0] or "demos"


def default_statistics(spec, episodes):
    """The statistics a run on `spec` normalises with unless told otherwise:
    the data directory's dataset_statistics.json (lamem-record writes it) if
    present, else computed from the episodes."""
    if not spec.startswith("synthetic:"):
        d = spec if os.path.isdir(spec) else os.path.dirname(spec)
        p = os.path.join(d, "dataset_statistics.json")
        if os.path.exists(p):
            return load_statistics(p)
    return statistics(episodes, dataset_name(spec))


def load_statistics(path):
    try:
        with open(path) as f:
            s = json.load(f)
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not JSON ({e})") from e
    if not isinstance(s, dict) or len(s) != 1:
        raise ValueError(f"{path}: expected one dataset, got {list(s) if isinstance(s, dict) else type(s).__name__}")
    a = next(iter(s.values())).get("action", {}) if isinstance(next(iter(s.values())), dict) else {}
    for k in ("q01", "q99", "mask"):
        if not isinstance(a.get(k), list) or len(a[k]) != 7:
            raise ValueError(f"{path}: action.{k} must be a list of 7 values")
    return s


class Normalizer:
    def __init__(self, stats):
        a = next(iter(stats.values()))["action"]
        self.q01 = torch.tensor(a["q01"], dtype=torch.float32)
        self.q99 = torch.tensor(a["q99"], dtype=torch.float32)
        self.mask = torch.tensor(a["mask"], dtype=torch.bool)

    def __call__(self, chunk):
        span = self.q99 - self.q01
        safe = torch.where(span > 0, span, torch.ones_like(span))
        x = (2 * (chunk - self.q01) / safe - 1).clamp(-1, 1)
        x = torch.where(span > 0, x, torch.zeros_like(x))
        return torch.where(self.mask, x, chunk)
