#!/usr/bin/python3
"""Does the memory carry what a memory task needs? (training/notebook/results-recipes-1-19.md, "Memory probe")

Closed-loop success mixes memory with control. This probe asks the memory
question alone, on the two tasks whose answer is shown only during the
intro and never again: cue (which of three identical bowls the lamp lit)
and hidden (which of the identical cups the ball rolled under). The
checkpoint is driven along the expert's demonstrations, its vaults built
from its own outputs step by step as at inference (policy_step.py), and at
every step after the intro whose goal is one of the look-alike candidates
(a bowl in cue, a cup in hidden) it measures, per vault:

  retrieved   the seeker's top-K (eq. 7) includes a unit covering an intro step
  intro mass  the weight of intro steps in the retrieved values, averaged
              over the K units: a merged unit's value is the average of the
              two it replaced (eq. 5), so it carries a weight per step
              (GradVault "w"); 1 = every retrieved value is intro frames

and, for Z_action, the candidate accuracy: how often the goal pointer
(perception.py GoalPointer, a training-only head taken from a training
state) reading Z_action ranks the right candidate's patch above the other
candidates' patches. Chance is the mean of 1 / candidates. It is reported
on two sets of steps (during the intro the expert's goal is never a
candidate):

  decision    the first --decision-steps eligible steps after the intro:
              the answer is gone and the arm has not yet moved towards it
  later       every eligible step after the intro; along the expert's
              trajectory the arm's approach gives the answer away, so a
              memory-free model beats chance here (decision is the test)

With a training state from train.py --memory-pointer-weight as --heads,
it also gives the decision accuracy of that run's memory pointer, which
reads the condensed memory tokens [M_short; M_long] directly: whether the
memory path carries the answer at all, whatever the LLM does with it.

Two more columns say whether the weaver listens to the memory at all (on
the "later" steps): mem attn, the action queries' last-layer attention mass
on the memory tokens of S_t (eq. 9), and Z shift, |Z_action - Z_action
without the memory tokens| / |Z_action without them|.

Reading it: retrieval that never reaches the intro blames the seeker or the
merging; retrieval that does with the pointer at chance means the memory
tokens do not bring the answer into Z_action.

Usage: /usr/bin/python3 training/lab/memory_probe.py --checkpoint runs/m1_full/checkpoint \\
           --heads runs/dag2/state.pt --data data/probe_mem [--episodes 30] [--out probe.json]
(--heads: a training/lab/pretrain.py or train.py state.pt holding the pointer head.)
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # training/
from lamem_train import runtime_env  # noqa: E402

if __name__ == "__main__":
    runtime_env.ensure()

import json  # noqa: E402

import torch  # noqa: E402

from eval_open_loop import load_inputs, tool_arguments  # noqa: E402
from lamem_train import perception, policy_step  # noqa: E402
from lamem_train.decision import CANDIDATE_KIND, candidates, decision_steps  # noqa: E402
from lamem_train.grad_vault import GradVault  # noqa: E402


def load_pointer(path, hidden, name="pointer", required=True):
    """A GoalPointer of a pretrain.py (key `name`) or train.py
    ("perception_heads", prefix `name`.) state; None if absent and not required."""
    st = torch.load(path, map_location="cpu", weights_only=False)
    sd = st.get(name)
    if sd is None and st.get("perception_heads"):
        sd = {k[len(name) + 1:]: v for k, v in st["perception_heads"].items() if k.startswith(name + ".")}
    if not sd:
        if not required:
            return None
        raise ValueError(f"{path}: no goal pointer head (train with --dense-weight and --target vlm)")
    p = perception.GoalPointer(hidden)
    p.load_state_dict(sd)
    p.eval()
    return p


def intro_stats(units, intro):
    """(any unit covers an intro step, mean intro weight) of retrieved units."""
    if not units:
        return 0.0, 0.0
    hit = any(u["first"] <= intro[-1] for u in units) if intro else False
    mass = sum(sum(w for s, w in u["w"].items() if s in intro) for u in units) / len(units)
    return float(hit), mass


@torch.no_grad()
def probe(model, cfg, mode, pointer, episodes, tok, n_decision=3, memory_pointer=None):
    grid = cfg.image_size // cfg.vision[0].patch
    out = {}
    for ep in episodes:
        if ep.task not in CANDIDATE_KIND:
            continue
        dec = set(decision_steps(ep, n_decision))  # raises without Step.objects/Step.state
        acc = out.setdefault(ep.task, dict(episodes=0, steps=0, candidate=0.0, chance=0.0,
                                           short_retrieved=0.0, short_intro_mass=0.0,
                                           long_retrieved=0.0, long_intro_mass=0.0,
                                           decision_steps=0, decision=0.0, decision_chance=0.0,
                                           mem_attention=0.0, z_shift=0.0, memory_decision=0.0))
        acc["episodes"] += 1
        ids = tok.encode(ep.instruction)
        short, long_ = GradVault(cfg.memory.capacity), GradVault(cfg.memory.capacity)
        intro = {t for t in range(len(ep)) if bool(ep.in_intro[t])}
        intro_sorted = sorted(intro)
        for t in range(len(ep)):
            trace = {}
            z, _ = policy_step.step(model, cfg, mode, short, long_, t, ep.images[t], ids, trace)
            found = candidates(ep, t)
            if found is None:
                continue
            g, cands = found
            obj = ep.objects[t]
            cells, _ = perception._cell(obj[cands, 2:4], cfg.image_size, grid)
            logits = pointer(z[None], trace["x_t"][None])[0]
            pick = cands[int(logits[cells].argmax())]
            if t in intro:
                continue
            if t in dec:
                acc["decision_steps"] += 1
                acc["decision"] += float(pick == g)
                acc["decision_chance"] += 1.0 / len(cands)
                if memory_pointer is not None and trace.get("memory") is not None:
                    m_logits = memory_pointer(trace["memory"][None], trace["x_t"][None])[0]
                    acc["memory_decision"] += float(cands[int(m_logits[cells].argmax())] == g)
            acc["steps"] += 1
            # How much the weaver listens to the memory at all: the action queries' last-layer attention on the
            # memory tokens (positions 1 .. x_start-1 of S_t, eq. 9), and how far Z_action moves without them.
            acc["mem_attention"] += float(trace["attn"][:, :, 1:trace["x_start"]].sum(-1).mean())
            if trace["x_start"] > 1:
                z0 = model.weaver(model.llm, ids, trace["x_t"], None, None)
                acc["z_shift"] += float((z - z0).norm() / z0.norm())
            acc["candidate"] += float(pick == g)
            acc["chance"] += 1.0 / len(cands)
            for name in ("short", "long"):
                hit, mass = intro_stats(trace.get("retrieved", {}).get(name, []), intro_sorted)
                acc[name + "_retrieved"] += hit
                acc[name + "_intro_mass"] += mass
    for a in out.values():
        averages(a)
    return out


COUNTS = ("episodes", "steps", "decision_steps")
PER_DECISION = ("decision", "decision_chance", "memory_decision")  # the rest are per "later" step


def averages(acc):
    """Turns one task's sums into means in place: PER_DECISION over the
    decision steps, every other sum over all eligible steps after the intro."""
    for k in acc:
        if k in PER_DECISION:
            acc[k] /= max(1, acc["decision_steps"])
        elif k not in COUNTS:
            acc[k] /= max(1, acc["steps"])


def main():
    ap = tool_arguments()
    ap.add_argument("--heads", required=True, help="state.pt with the goal pointer head")
    ap.add_argument("--episodes", type=int, default=0, help="first N episodes only (0: all)")
    ap.add_argument("--decision-steps", type=int, default=3,
                    help="eligible steps right after the intro counted as the decision (before the expert's own "
                         "motion towards the answer gives it away)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    model, cfg, mode, variant, _, tok, episodes = load_inputs(args.checkpoint, args.data, args.episodes,
                                                              "memory_probe.py")
    try:
        pointer = load_pointer(args.heads, cfg.llm.hidden)
        memory_pointer = load_pointer(args.heads, cfg.llm.hidden, "memory_pointer", required=False)
        res = probe(model, cfg, mode, pointer, episodes, tok, args.decision_steps, memory_pointer)
    except (OSError, ValueError, KeyError, RuntimeError) as e:
        sys.exit(f"memory_probe.py: {type(e).__name__}: {e}")
    if not res:
        sys.exit(f"memory_probe.py: {args.data} holds no {'/'.join(CANDIDATE_KIND)} episode")
    print(f"{variant} ({args.checkpoint}) on {args.data}, pointer from {args.heads}")
    print("candidate accuracy of the goal pointer on Z_action (chance in brackets): decision = the first "
          f"{args.decision_steps} eligible steps after the intro, later = every eligible step after it")
    print(f"{'task':<8} {'eps':>4} {'decision':>14} {'later':>14} {'steps':>6} "
          f"{'short hit':>10} {'short mass':>11} {'long hit':>9} {'long mass':>10} {'mem attn':>9} {'Z shift':>8}")
    if memory_pointer is not None:
        print("decision accuracy of the memory pointer (train.py --memory-pointer-weight) on [M_short; M_long]: " +
              ", ".join(f"{t} {r['memory_decision']:.3f}" for t, r in res.items()))
    for task, r in res.items():
        cell = lambda a, c: f"{a:.3f} [{c:.2f}]"
        print(f"{task:<8} {r['episodes']:>4} "
              f"{cell(r['decision'], r['decision_chance']):>14} {cell(r['candidate'], r['chance']):>14} "
              f"{r['steps']:>6} {r['short_retrieved']:>10.3f} {r['short_intro_mass']:>11.3f} "
              f"{r['long_retrieved']:>9.3f} {r['long_intro_mass']:>10.3f} {r['mem_attention']:>9.3f} "
              f"{r['z_shift']:>8.3f}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(dict(variant=variant, checkpoint=args.checkpoint, heads=args.heads, data=args.data,
                           results=res), f, indent=2)


if __name__ == "__main__":
    main()
