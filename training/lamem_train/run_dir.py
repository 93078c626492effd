"""A run directory's state file, shared by train.py and pretrain.py: a new
run never overwrites an existing state.pt, and --resume continues only with
the settings the state was made with (a budget may change, nothing else)."""

import os
import sys

import torch


def open_run(args, tool, fixed, optional=None):
    """Creates args.out if needed. Returns (state_path, state or None); exits
    with a one-line error naming `tool` on a refused or unreadable resume.
    `optional` gives the value a setting absent from older states had."""
    optional = optional or {}
    os.makedirs(args.out, exist_ok=True)
    state_path = os.path.join(args.out, "state.pt")
    if not args.resume:
        if os.path.exists(state_path):
            sys.exit(f"{tool}: {state_path} exists: pass --resume or use a new --out")
        return state_path, None
    if not os.path.exists(state_path):
        sys.exit(f"{tool}: --resume: no {state_path}")
    try:
        state = torch.load(state_path)
    except Exception as e:  # a truncated or foreign file
        sys.exit(f"{tool}: --resume: cannot read {state_path}: {e}")
    for k in fixed:
        was = state["args"].get(k, optional.get(k))
        if was != getattr(args, k):
            sys.exit(f"{tool}: --resume: {k} was {was!r}, now {getattr(args, k)!r}")
    return state_path, state


def load_init(path):
    """An --init source: a training state (a dict with "model") or a checkpoint
    directory (its model.safetensors, e.g. the shipped default), as {"model": ...}."""
    if os.path.isdir(path):
        from lamem_ref.safetensors_io import load_file
        weights = os.path.join(path, "model.safetensors")
        if not os.path.exists(weights):
            raise ValueError(f"--init {path}: a directory without model.safetensors")
        return {"model": load_file(weights), "args": {"target": "vlm"}}
    return torch.load(path)
