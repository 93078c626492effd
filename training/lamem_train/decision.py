"""The decision steps of a memory task (training/notebook/training-recipes-1-19.md, "Ninth recipe").

In cue and hidden the answer (which of the look-alike candidates is the
goal) is shown only during the intro; in sequence it is which button comes
next, after each press (AT_EACH_CHANGE); in restore it is where the block
started, once it has visited the plate (RETURN_TO_START). Right after it the answer is gone
from the frame and the arm has not yet moved towards it, so the first few
steps whose goal is a candidate are the only ones where nothing but the
memory can tell the policy where to go. Later steps are answered by the
arm's own approach (the copycat shortcut, RESULTS.md "Seventh recipe").

memory_probe.py scores a model on these steps; train.py --decision-weight
weights the loss on them and --decision-only trains on them alone.

AnswerHead is the training-only read-out of train.py --answer-weight: a
linear score on the LLM's output at each of X_t's patches, softmaxed over
the candidates' patches at a decision step. It is the memory drill's
read-out (training/notebook/results-recipes-1-19.md, "Eleventh recipe",
W13: it binds raw units through the weaver within one epoch), moved into the
memory stage so the memory path gets a direct signal for the answer instead
of only the diffusion loss of a chunk. Never exported.

The functions are pure functions of a recorded episode and thread-safe;
AnswerHead is a torch module and is not.
"""

import torch

from . import perception

# task -> kind of its look-alike candidates (world.h Kind; docs/DATA.md Step.objects)
CANDIDATE_KIND = {"cue": 1, "hidden": 3, "sequence": 4}  # bowl, cup, button
# Tasks whose answer is needed again at each change of goal, not once after the intro: in sequence (a, b, a, c) the
# arm over a that has just pressed it looks the same both times, and the next button is b the first time, c the second.
AT_EACH_CHANGE = ("sequence",)
# Tasks whose goal, once it matters, is a place that no object marks any more: in restore, the block's start after
# the block has visited the plate. The answer is that place's patch among all of X_t's patches.
RETURN_TO_START = ("restore",)
BLOCK, PLATE = 0, 2  # world.h Kind


def _moved_block(ep):
    """Index of the block the expert carries (the first block held at some step), or None."""
    held = (ep.objects[:, :, 8] > 0.5) & (ep.objects[:, :, 0] == BLOCK)
    ever = held.any(dim=0).nonzero()
    return int(ever[0]) if len(ever) else None


def _return_steps(ep, n):
    """restore: the first n steps whose waypoint is at the block's start, after it was at a plate."""
    b = _moved_block(ep)
    if b is None:
        return []
    start = ep.objects[0, b, 4:6]
    plates = ep.objects[0, ep.objects[0, :, 0] == PLATE, 4:6]
    out, visited = [], False
    for t in range(len(ep)):
        wp = ep.states[t, 5:7]
        if len(plates) and float((plates - wp).norm(dim=-1).min()) < perception.GOAL_RADIUS:
            visited = True
        elif visited and float((start - wp).norm()) < perception.GOAL_RADIUS:
            out.append(t)
            if len(out) == n:
                break
    return out


def goal_object(objects, state):
    """Index of the object the expert heads for at this step, or None (the
    rule of perception.goal_pixels): nearest footprint to the waypoint within
    GOAL_RADIUS, not held, visible."""
    d = (objects[:, 4:6] - state[5:7]).norm(dim=-1)
    d = d.masked_fill((objects[:, 8] > 0.5) | (objects[:, 7] < 0.5), float("inf"))
    best = int(d.argmin())
    return best if float(d[best]) < perception.GOAL_RADIUS else None


def candidates(ep, t):
    """(goal index, candidate indices) at step t if the expert's goal is one
    of at least two visible, unheld look-alikes; else None."""
    kind = CANDIDATE_KIND.get(ep.task)
    if kind is None:
        return None
    obj = ep.objects[t]
    g = goal_object(obj, ep.states[t])
    if g is None or int(obj[g, 0]) != kind:
        return None
    cands = [i for i in range(len(obj)) if int(obj[i, 0]) == kind and obj[i, 7] > 0.5 and obj[i, 8] < 0.5]
    return (g, cands) if len(cands) >= 2 else None


def decision_steps(ep, n=3):
    """The first n eligible steps after the intro; for AT_EACH_CHANGE tasks the
    first n eligible steps after each change of goal (sorted list; empty for a
    task without look-alike candidates)."""
    if ep.task not in CANDIDATE_KIND and ep.task not in RETURN_TO_START:
        return []
    if ep.objects is None or ep.states is None:
        raise ValueError(f"{ep.task}/{ep.seed}: recorded without Step.objects/Step.state")
    if ep.task in RETURN_TO_START:
        return _return_steps(ep, n)
    out = []
    if ep.task in AT_EACH_CHANGE:
        prev, left = None, 0
        for t in range(len(ep)):
            found = candidates(ep, t)
            if found is None:
                continue
            if prev is not None and found[0] != prev:
                left = n
            if left:
                out.append(t)
                left -= 1
            prev = found[0]
        return out
    for t in range(len(ep)):
        if len(out) == n:
            break
        if not bool(ep.in_intro[t]) and candidates(ep, t) is not None:
            out.append(t)
    return out


def answer_cells(ep, t, image_size, grid):
    """(patch index of every candidate [n] long, index of the goal among
    them) at decision step t, the candidates' pixels on the patch grid; for
    RETURN_TO_START tasks every patch is a candidate and the goal is the
    start's."""
    if ep.task in RETURN_TO_START:
        start, _ = perception._cell(ep.objects[0, _moved_block(ep), 2:4], image_size, grid)
        return torch.arange(grid * grid), int(start)
    g, cands = candidates(ep, t)
    cells, _ = perception._cell(ep.objects[t][cands, 2:4], image_size, grid)
    return cells, cands.index(g)


class AnswerHead(torch.nn.Module):
    """logit_p = w . h_p + b over the LLM's outputs h at X_t's patches."""

    def __init__(self, dim):
        super().__init__()
        self.w = torch.nn.Linear(dim, 1)

    def loss(self, h_x, cells, goal):
        """h_x [P, C], cells [n] -> (cross-entropy over the candidates, hit)."""
        logits = self.w(h_x)[..., 0][cells]
        return torch.nn.functional.cross_entropy(logits[None], torch.tensor([goal])), int(logits.argmax()) == goal
