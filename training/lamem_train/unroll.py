"""Truncated backpropagation through an episode (training/notebook/training-recipes-1-19.md, "Unroll").

A Stream walks one episode at a time from step 0, so its vaults are built
from the model's own outputs exactly as at inference. An iteration takes
the next window of W consecutive steps of each of B streams:

  for each stream: run W steps (policy_step.step), each adding the repeated
  diffusion loss of its chunk; backward the window's mean loss (/ B);
  detach the vaults (their contents become leaves: history is cut at the
  window boundary, the memory itself carries on into the next window).
  then one optimizer step.

Inside the window a value written at step t and read at step t' > t is
part of the graph, so the loss at t' trains C_s (curator.*) and, through
H_action in the long vault, the step-t VLM. Top-K selection is not
differentiated. A window stops at the end of an episode; the stream then
starts the next episode from the data order with empty vaults. The loss at
a memory task's decision steps (decision.py) may be weighted, or taken
there alone (train.py --decision-weight, --decision-only). With
--decision-only, --rehearse N adds one rehearsal stream that walks the
episodes without a decision step in ordinary windows of N steps, the loss at
every step: the LLM learns the decision without forgetting the control it
was initialised with (training/notebook/training-recipes-1-19.md, "Fifteenth recipe"); --prefix-weight
W takes the loss at the prefix's other steps after the intro too, weighted
W, so the steps before the decision are trained with the episode's own
memory in the vaults ("Sixteenth recipe"); --rehearse-all walks the episodes
with a decision step in the rehearsal stream too ("Eighteenth recipe").
With a teacher (distill.py), the rehearsal stream's steps of episodes without
a decision step also take distill_weight times the distance of Z_action to
the memory-free teacher's.

Not thread-safe.
"""

import random

import torch

from .diffusion_loss import diffusion_loss
from .grad_vault import GradVault
from . import decision, distill, policy_step


class EpisodeOrder:
    """Deterministic endless order: a seeded shuffle of all episodes per epoch."""

    def __init__(self, n, seed):
        self.n, self.seed = n, seed
        self.epoch, self.pos = 0, 0
        self._perm = self._make()

    def _make(self):
        p = list(range(self.n))
        random.Random(self.seed * 7919 + self.epoch).shuffle(p)
        return p

    def next(self):
        if self.pos == self.n:
            self.epoch, self.pos = self.epoch + 1, 0
            self._perm = self._make()
        i = self._perm[self.pos]
        self.pos += 1
        return i

    def state(self):
        return dict(epoch=self.epoch, pos=self.pos)

    def load(self, s):
        self.epoch, self.pos = s["epoch"], s["pos"]
        self._perm = self._make()


class Stream:
    def __init__(self, capacity):
        self.capacity = capacity
        self.episode, self.t = None, 0
        self.short, self.long = GradVault(capacity), GradVault(capacity)

    def start(self, episode_index):
        self.episode, self.t = episode_index, 0
        self.short, self.long = GradVault(self.capacity), GradVault(self.capacity)

    def state(self):
        return dict(episode=self.episode, t=self.t, short=self.short.state(), long=self.long.state())

    def load(self, s):
        self.episode, self.t = s["episode"], s["t"]
        self.short, self.long = GradVault.from_state(s["short"]), GradVault.from_state(s["long"])


class Trainer:
    """Holds what an iteration needs; train.py owns the loop around it."""

    def __init__(self, model, cfg, mode, episodes, prompts, targets, abar, window, streams, repeats, p_uncond, seed,
                 readout=None, aux_weight=0.0, perception_heads=None, state_targets=None, state_weight=0.0,
                 dense_targets=None, dense_weight=0.0, relational_weight=0.0, memory_pointer_weight=0.0,
                 decisions=None, decision_weight=1.0, decision_only=False, rehearse=0, prefix_weight=0.0,
                 rehearse_all=False, states=None, open_gate_weight=0.0, answer_head=None, answer_weight=0.0,
                 teacher=None, distill_weight=0.0):
        self.model, self.cfg, self.mode = model, cfg, mode
        self.states = states  # per episode the normalised q_t [T, S] when the config declares a state, else None
        self.readout, self.aux_weight = readout, aux_weight  # action_readout.py (training-only head)
        # perception.py (training-only): {"x_t": StateReadout, "z_action": StateReadout}, per-episode targets [T, 9]
        self.perception_heads, self.state_targets, self.state_weight = perception_heads, state_targets, state_weight
        # and, with dense_weight, "patches" (PatchReadout) and "pointer" (GoalPointer), per-episode patch_targets;
        # with a "relational" head (relational.py) too, weighted by relational_weight (targets need "uv")
        self.dense_targets, self.dense_weight = dense_targets, dense_weight
        self.relational_weight = relational_weight
        # and, with memory_pointer_weight, "memory_pointer" (GoalPointer from [M_short; M_long] instead of Z_action)
        self.memory_pointer_weight = memory_pointer_weight
        # With memory.gate tanh: at each decision step the same step once more with every gate forced open
        # (tanh g = 1), its diffusion loss times open_gate_weight, so the memory path learns while the gates are
        # still shut (through a shut gate its gradient is ~tanh g: training/notebook/memory-stage-runs.md)
        self.open_gate_weight = open_gate_weight
        # With answer_weight > 0 (decision.AnswerHead): at each decision step the candidate cross-entropy of the
        # LLM's output at X_t's patches, on the pass as trained and (with open_gate_weight) on the open pass too.
        # The diffusion loss of a chunk is a weak signal for which look-alike is the goal; the drill's read-out
        # binds at once (decision.py). answer_hits counts hits and decisions, as trained and open, since the last
        # answer_report().
        if answer_weight < 0 or (answer_weight and answer_head is None):
            raise ValueError("answer_weight needs an answer_head and must be >= 0")
        self.answer_head, self.answer_weight = answer_head, answer_weight
        self.answer_hits = [0, 0, 0, 0]
        self.answer_tasks = {}  # task -> [hits, decisions] as trained, since the last answer_by_task()
        # With distill_weight > 0 (distill.py): on the rehearsal stream's episodes without a decision step, where the
        # memory has nothing to add, Z_action is pulled toward a frozen memory-free teacher's; distill_sum holds
        # the summed relative distance and its count since the last distill_report().
        if distill_weight < 0 or (distill_weight and (teacher is None or not rehearse)):
            raise ValueError("distill_weight needs a teacher and a rehearsal stream and must be >= 0")
        self.teacher, self.distill_weight = teacher, distill_weight
        self.distill_sum = [0.0, 0]
        self.grid = cfg.image_size // cfg.vision[0].patch
        # decision.py: per-episode decision steps (sorted lists), whose step loss is scaled by decision_weight;
        # with decision_only the loss is taken at them alone, and a window is an episode's prefix up to the last
        # of them (steps before it only build the vaults), so every iteration starts a new episode
        self.decisions = decisions
        self.decision_weight, self.decision_only = decision_weight, decision_only
        # With prefix_weight > 0 (decision_only only) the prefix's other steps after the intro take the loss too, at
        # that weight: without it cue's approach and grasp are never trained with cue's memory in the vaults
        # (RESULTS.md, "Sixteenth recipe"). The intro's steps stay loss-free: the arm is frozen there.
        if prefix_weight < 0 or (prefix_weight and not decision_only):
            raise ValueError("prefix_weight needs decision_only and must be >= 0")
        self.prefix_weight = prefix_weight
        self.episodes, self.prompts, self.targets = episodes, prompts, targets
        self.abar, self.window, self.repeats, self.p_uncond = abar, window, repeats, p_uncond
        # The decision streams draw from the episodes with a decision step; with rehearse > 0 (decision_only only)
        # one more stream walks the others (the control and the remaining memory tasks) rehearse steps at a time.
        self.rehearse = rehearse
        if rehearse and not decision_only:
            raise ValueError("rehearse needs decision_only (without it every episode is trained whole already)")
        every = list(range(len(episodes)))
        self.pool = [i for i in every if decisions[i]] if decision_only else every
        # rehearse_all: the episodes with a decision step are walked whole too, so what comes after the decision
        # (in cue the carry and the release over the chosen bowl) is trained with the episode's memory in the vaults
        if rehearse_all and not rehearse:
            raise ValueError("rehearse_all needs rehearse")
        self.rehearsal_pool = [i for i in every if rehearse_all or not decisions[i]] if rehearse else []
        if rehearse and not self.rehearsal_pool:
            raise ValueError("rehearse: every episode has a decision step, there is nothing to rehearse")
        self.order = EpisodeOrder(len(self.pool), seed)
        self.rehearsal_order = EpisodeOrder(len(self.rehearsal_pool), seed + 1) if rehearse else None
        self.streams = [Stream(cfg.memory.capacity) for _ in range(streams)]
        self.rehearsal = Stream(cfg.memory.capacity) if rehearse else None
        self.seed = seed

    def _window(self, s, gen, rehearsal=False):
        only = self.decision_only and not rehearsal  # a decision stream: the prefix up to the last decision step
        if only or s.episode is None or s.t >= len(self.episodes[s.episode]):
            s.start(self.rehearsal_pool[self.rehearsal_order.next()] if rehearsal else self.pool[self.order.next()])
        ep = self.episodes[s.episode]
        dec = set(self.decisions[s.episode]) if self.decisions is not None else set()
        end = max(dec) + 1 if only else len(ep)
        window = self.rehearse if rehearsal else self.window
        losses, steps = [], 0
        while (only or steps < window) and s.t < end:
            trace = {}
            z, extra = policy_step.step(self.model, self.cfg, self.mode, s.short, s.long, s.t, ep.images[s.t],
                                        self.prompts[s.episode], trace,
                                        self.states[s.episode][s.t] if self.states is not None else None)
            steps += 1
            if only and s.t not in dec and (not self.prefix_weight or bool(ep.in_intro[s.t])):
                s.t += 1
                continue
            a0 = self.targets[s.episode][s.t]
            loss_t = diffusion_loss(self.model.action_expert, self.abar, a0, z, extra, gen, self.repeats,
                                    self.p_uncond)
            answer = self.answer_weight > 0 and s.t in dec
            if answer:
                cells, goal = decision.answer_cells(ep, s.t, self.cfg.image_size, self.grid)
                p = trace["x_t"].shape[0]
                l_ans, hit = self.answer_head.loss(trace["h"][trace["x_start"]:trace["x_start"] + p], cells, goal)
                loss_t = loss_t + self.answer_weight * l_ans
                self.answer_hits[0] += hit
                self.answer_hits[2] += 1
                per_task = self.answer_tasks.setdefault(ep.task, [0, 0])
                per_task[0] += hit
                per_task[1] += 1
            if self.open_gate_weight > 0 and s.t in dec and self.model.weaver.gated:
                m_s, m_l = trace["woven"]
                hidden = {}
                z_open = self.model.weaver(self.model.llm, self.prompts[s.episode], trace["x_t"], m_s, m_l,
                                           s_t=trace["s_t"], gate=1.0, hidden=hidden)
                loss_t = loss_t + self.open_gate_weight * diffusion_loss(
                    self.model.action_expert, self.abar, a0, z_open, extra, gen, self.repeats, self.p_uncond)
                if answer:
                    l_open, hit = self.answer_head.loss(hidden["h"][trace["x_start"]:trace["x_start"] + p],
                                                        cells, goal)
                    loss_t = loss_t + self.open_gate_weight * self.answer_weight * l_open
                    self.answer_hits[1] += hit
                    self.answer_hits[3] += 1
            if rehearsal and self.distill_weight > 0 and not (self.decisions and self.decisions[s.episode]):
                z_teacher = self.teacher.z_action(ep.images[s.t], self.prompts[s.episode],
                                                  self.states[s.episode][s.t] if self.states is not None else None)
                l_dist = distill.loss(z, z_teacher)
                loss_t = loss_t + self.distill_weight * l_dist
                self.distill_sum[0] += float(l_dist)
                self.distill_sum[1] += 1
            if self.readout is not None and self.aux_weight > 0:
                loss_t = loss_t + self.aux_weight * self.readout.loss(z, a0)
            if self.perception_heads and self.state_weight > 0:
                tgt = self.state_targets[s.episode][s.t]
                loss_t = loss_t + self.state_weight * (self.perception_heads["x_t"].loss(trace["x_t"], tgt) +
                                                       self.perception_heads["z_action"].loss(z, tgt))
            if self.dense_targets is not None:
                tg = {k: v[s.t:s.t + 1] for k, v in self.dense_targets[s.episode].items()}
                x = trace["x_t"][None]
                if self.dense_weight > 0:
                    loss_t = loss_t + self.dense_weight * (
                        self.perception_heads["patches"].loss(x, tg) +
                        self.perception_heads["pointer"].loss(z[None], x, tg["goal"]))
                if self.memory_pointer_weight > 0 and trace["memory"] is not None:
                    loss_t = loss_t + self.memory_pointer_weight * self.perception_heads["memory_pointer"].loss(
                        trace["memory"][None], x, tg["goal"])
                if self.relational_weight > 0:
                    loss_t = loss_t + self.relational_weight * self.perception_heads["relational"].loss(
                        x, z[None], trace["attn"][None], trace["x_start"], tg["uv"], tg["goal"], tg["tip"])
            losses.append(loss_t * (self.decision_weight if s.t in dec else self.prefix_weight if only else 1.0))
            s.t += 1
        return torch.stack(losses).mean(), steps

    def answer_report(self):
        """-> (as-trained accuracy, open-gate accuracy, decisions) of the answer head since the last call; an
        accuracy is nan where no decision was scored (the open pass runs only with open_gate_weight)."""
        hit, hit_open, n, n_open = self.answer_hits
        self.answer_hits = [0, 0, 0, 0]
        return (hit / n if n else float("nan"), hit_open / n_open if n_open else float("nan"), n)

    def answer_by_task(self):
        """-> {task: (as-trained accuracy, decisions)} since the last call."""
        out = {t: (h / n, n) for t, (h, n) in sorted(self.answer_tasks.items())}
        self.answer_tasks = {}
        return out

    def distill_report(self):
        """-> (mean relative distance to the teacher, steps) since the last call (nan where none was scored)."""
        total, n = self.distill_sum
        self.distill_sum = [0.0, 0]
        return (total / n if n else float("nan"), n)

    def iteration(self, it):
        """Forward + backward of one window per stream (gradients accumulate
        in .grad; the caller clips and steps). Returns (mean loss, steps).
        Randomness comes from a generator seeded by (seed, it), so a resumed
        run draws exactly what an uninterrupted one would."""
        gen = torch.Generator().manual_seed(self.seed * 1000003 + it)
        walks = [(s, False) for s in self.streams] + ([(self.rehearsal, True)] if self.rehearsal else [])
        total, steps = 0.0, 0
        for s, rehearsal in walks:
            loss, n = self._window(s, gen, rehearsal)
            (loss / len(walks)).backward()
            s.short.detach_()
            s.long.detach_()
            total += float(loss) / len(walks)
            steps += n
        return total, steps

    def state(self):
        st = dict(order=self.order.state(), streams=[s.state() for s in self.streams])
        if self.rehearsal:
            st.update(rehearsal_order=self.rehearsal_order.state(), rehearsal=self.rehearsal.state())
        return st

    def load(self, st):
        self.order.load(st["order"])
        if self.rehearsal:
            self.rehearsal_order.load(st["rehearsal_order"])
            self.rehearsal.load(st["rehearsal"])
        if len(st["streams"]) != len(self.streams):
            raise ValueError(f"resume: state has {len(st['streams'])} streams, run asks for {len(self.streams)}")
        for s, ss in zip(self.streams, st["streams"]):
            s.load(ss)
