#!/usr/bin/python3
"""Trains LaMem-VLA end to end on expert demonstrations, on CPU, and exports
a checkpoint directory the C++ engine loads (training/notebook/training-recipes-1-19.md).

  /usr/bin/python3 training/train.py --data <demos file|dir|synthetic:N> \\
      --variant full --steps 600 --minutes 45 --out runs/full [--resume]

One iteration = one window of --window consecutive steps of each of
--streams episodes (truncated BPTT through the vaults, lamem_train/unroll.py),
--repeats diffusion draws per step (CogACT), AdamW, then one optimizer step.
The run stops at --steps iterations or --minutes of training (summed over
sittings), whichever comes first; --resume continues from <out>/state.pt
(same data, variant and loop settings; a budget may be raised). SIGINT or
SIGTERM stops at the next iteration boundary with the state saved.

Writes <out>/state.pt (resumable), loss.csv, loss.png, run.json and
<out>/checkpoint/ (config.json with memory.consumer = weaver, policy_side or
raw_retrieval; model.safetensors; tokenizer.model; dataset_statistics.json).
--resume of a run that already reached its budget trains nothing and
re-exports the checkpoint with the current code (training/lab/export_run.py does
the same from state.pt alone, without the data).
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lamem_train import runtime_env  # noqa: E402

if __name__ == "__main__":
    runtime_env.ensure()  # re-executes once, before torch is imported

import argparse  # noqa: E402
import contextlib  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import signal  # noqa: E402
import time  # noqa: E402

import torch  # noqa: E402

from lamem_ref.action_expert import alphas_cumprod  # noqa: E402
from lamem_ref.config import action_representation, load_config, state_dim  # noqa: E402
from lamem_ref.tokenizer import PromptTokenizer  # noqa: E402
from lamem_train import action_space, curves, data, decision, distill, export, perception, relational, run_dir  # noqa: E402
from lamem_train.ema import WeightAverage  # noqa: E402
from lamem_train.action_readout import ActionReadout  # noqa: E402
from lamem_train.build_model import build  # noqa: E402
from lamem_train.progress import Progress  # noqa: E402
from lamem_train.unroll import Trainer  # noqa: E402
from lamem_train.variants import VARIANTS, apply_variant  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# Settings a resumed run must share with the run it continues.
FIXED = ("data", "variant", "config", "window", "streams", "repeats", "p_uncond", "seed", "lr", "warmup",
         "weight_decay", "clip", "schedule_steps", "aux_weight", "init", "state_weight",
         "dense_weight", "relational_weight", "train_only", "tasks", "memory_pointer_weight", "decision_weight",
         "decision_only", "decision_steps", "rehearse", "prefix_weight", "rehearse_all", "llm_lr_scale",
         "gate_lr_scale", "open_gate_weight", "answer_weight", "distill_from", "distill_weight", "decision_tasks", "ema")
OPTIONAL = {"aux_weight": 0.0, "init": "", "state_weight": 0.0, "dense_weight": 0.0, "relational_weight": 0.0,
            "train_only": "", "tasks": "", "memory_pointer_weight": 0.0, "decision_weight": 1.0,
            "decision_only": False, "decision_steps": 3, "rehearse": 0,
            "prefix_weight": 0.0, "rehearse_all": False, "llm_lr_scale": 1.0, "gate_lr_scale": 10.0,
            "open_gate_weight": 0.0, "answer_weight": 0.0, "distill_from": "", "distill_weight": 0.0,
            "decision_tasks": "", "ema": 0.0}  # absent from states of older runs


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="demonstration file or directory (docs/DATA.md), or synthetic:N")
    ap.add_argument("--variant", default="full", choices=list(VARIANTS))
    ap.add_argument("--out", required=True, help="run directory")
    ap.add_argument("--resume", action="store_true", help="continue from <out>/state.pt")
    ap.add_argument("--steps", type=int, default=0, help="stop after this many iterations (0: no limit)")
    ap.add_argument("--minutes", type=float, default=0.0, help="stop after this much training time (0: no limit)")
    ap.add_argument("--config", default=os.path.join(ROOT, "configs/tiny.json"))
    ap.add_argument("--tokenizer", default=os.path.join(ROOT, "checkpoints/tiny-untrained/tokenizer.model"))
    ap.add_argument("--stats", default="", help="dataset_statistics.json to normalise with (default: "
                    "<data dir>/dataset_statistics.json if present, else computed from the data)")
    ap.add_argument("--window", type=int, default=8, help="W: steps per unrolled window")
    ap.add_argument("--streams", type=int, default=2, help="B: episodes (windows) per iteration")
    ap.add_argument("--repeats", type=int, default=4, help="diffusion draws per chunk (CogACT)")
    ap.add_argument("--p-uncond", type=float, default=0.1, help="probability of the null condition (CFG)")
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--warmup", type=int, default=50, help="linear warmup iterations")
    ap.add_argument("--schedule-steps", type=int, default=0,
                    help="cosine decay to 10%% over this many iterations (default: --steps; 0 = constant)")
    ap.add_argument("--weight-decay", type=float, default=0.01)
    ap.add_argument("--aux-weight", type=float, default=0.0,
                    help="weight of the training-only action readout from Z_action (lamem_train/action_readout.py; "
                         "0 = off, the paper's loss only)")
    ap.add_argument("--init", default="",
                    help="start from a stage-1 run (training/lab/pretrain.py <run>/state.pt): the vision towers and "
                         "projector, after --target vlm also the LLM and weaver, after --diffusion-weight the "
                         "action expert; its readouts seed the X_t (and Z_action) perception heads")
    ap.add_argument("--state-weight", type=float, default=0.0,
                    help="weight of the training-only perception heads (lamem_train/perception.py): the true "
                         "state regressed from X_t and from Z_action; needs demos with Step.state (0 = off)")
    ap.add_argument("--dense-weight", type=float, default=0.0,
                    help="with --state-weight: weight of two more training-only heads, the per-patch targets on "
                         "X_t and the goal pointer from Z_action (perception.py; needs Step.objects; 0 = off)")
    ap.add_argument("--relational-weight", type=float, default=0.0,
                    help="with --dense-weight: weight of the relational terms (lamem_train/relational.py: where "
                         "the goal is relative to the fingertip, from Z_action; 0 = off)")
    ap.add_argument("--memory-pointer-weight", type=float, default=0.0,
                    help="weight of a training-only goal pointer read from the condensed "
                         "memory tokens [M_short; M_long] (perception.GoalPointer, always trained): a direct signal "
                         "for the memory path to carry where the goal is (training/notebook/training-recipes-1-19.md; 0 = off)")
    ap.add_argument("--train-only", default="",
                    help="comma-separated parameter-name prefixes: train only these (e.g. 'memory' = "
                         "MEMORY_PREFIXES: curator, seeker, condenser and the weaver's source embeddings) and "
                         "freeze the rest of the model and the training-only heads at their --init values "
                         "(default: train everything)")
    ap.add_argument("--tasks", default="",
                    help="comma-separated task names: train on these tasks' episodes only (default: all)")
    ap.add_argument("--decision-weight", type=float, default=1.0,
                    help="scale of the loss at a memory task's decision steps (lamem_train/decision.py: the first "
                         "--decision-steps steps after cue's or hidden's intro whose goal is a look-alike, and those of "
                         "--decision-tasks)")
    ap.add_argument("--decision-only", action="store_true",
                    help="train on the decision steps alone: each window is an episode's prefix up to its last "
                         "decision step, the earlier steps only build the vaults; episodes without one are dropped "
                         "(or rehearsed, --rehearse)")
    ap.add_argument("--decision-steps", type=int, default=3, help="decision steps per episode")
    ap.add_argument("--decision-tasks", default="",
                    help="comma-separated: only these tasks' episodes have decision steps (default: every task "
                         "lamem_train/decision.py knows: cue, hidden, sequence, restore)")
    ap.add_argument("--rehearse", type=int, default=0,
                    help="with --decision-only: keep the episodes without a decision step and walk them in one more "
                         "stream, this many steps per iteration with the loss at every step, so that the control the "
                         "model was initialised with is not forgotten (0 = off: they are dropped)")
    ap.add_argument("--rehearse-all", action="store_true",
                    help="with --rehearse: the rehearsal stream walks the episodes with a decision step too, whole, "
                         "the loss at every step (what comes after the decision: cue's carry and release)")
    ap.add_argument("--prefix-weight", type=float, default=0.0,
                    help="with --decision-only: take the loss at the prefix's other steps after the intro too (the "
                         "approach and grasp before cue's decision), scaled by this; they are then trained with the "
                         "episode's own memory in the vaults (0 = off: they only build the vaults)")
    ap.add_argument("--ema", type=float, default=0.0,
                    help="decay of an exponential moving average of the trained model weights, which the "
                         "checkpoint is then exported from (warmed up as min(decay, (1+i)/(10+i)); 0 = off: the "
                         "live weights)")
    ap.add_argument("--llm-lr-scale", type=float, default=1.0,
                    help="the LLM's learning rate as a fraction of --lr (a memory stage that trains the LLM gently)")
    ap.add_argument("--gate-lr-scale", type=float, default=10.0,
                    help="memory.gate tanh: the gates' learning rate as a multiple of --lr, without weight decay "
                         "(they start at 0 and the memory path learns only once they open)")
    ap.add_argument("--open-gate-weight", type=float, default=0.0,
                    help="memory.gate tanh: at each decision step also the loss of the same step with every gate "
                         "open (tanh g = 1), times this, so the memory path learns while the gates are shut (0 = off)")
    ap.add_argument("--answer-weight", type=float, default=0.0,
                    help="with --decision-only: at each decision step a training-only read-out of the LLM's "
                         "output at X_t's patches names the goal among the candidates' patches (decision.AnswerHead, "
                         "the memory drill's read-out), its cross-entropy times this (with --open-gate-weight on "
                         "the open pass too); every 50 iterations its accuracy is printed (0 = off)")
    ap.add_argument("--distill-from", default="",
                    help="a memory-free policy (checkpoint directory or train.py state, e.g. checkpoints/tiny-tabletop-no-memory) "
                         "to distil toward (lamem_train/distill.py)")
    ap.add_argument("--distill-weight", type=float, default=0.0,
                    help="with --distill-from and --rehearse: on the rehearsal stream's episodes without a decision "
                         "step, this times the relative distance of Z_action to the teacher's; every 50 iterations "
                         "the distance is printed (0 = off)")
    ap.add_argument("--clip", type=float, default=1.0, help="gradient norm clip")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1,
                    help="torch threads (1 is fastest when the 2 cores are shared; training/notebook/training-recipes-1-19.md)")
    ap.add_argument("--save-every-s", type=float, default=120.0)
    ap.add_argument("--export-dtype", default="F16", choices=["F32", "F16", "BF16"])
    ap.add_argument("--no-export", action="store_true")
    args = ap.parse_args(argv)
    if args.schedule_steps == 0:
        args.schedule_steps = args.steps
    for k in ("window", "streams", "repeats"):
        if getattr(args, k) < 1:
            ap.error(f"--{k} must be >= 1")
    if args.steps < 0 or args.minutes < 0:
        ap.error("--steps and --minutes must be >= 0")
    if args.steps == 0 and args.minutes == 0:
        ap.error("give a budget: --steps and/or --minutes")
    if args.relational_weight > 0 and (args.dense_weight <= 0 or args.state_weight <= 0):
        ap.error("--relational-weight needs --state-weight and --dense-weight")
    if args.memory_pointer_weight > 0 and args.variant == "no_memory":
        ap.error("--memory-pointer-weight needs a variant with memory")
    if args.decision_weight < 0 or args.decision_steps < 1:
        ap.error("--decision-weight must be >= 0 and --decision-steps >= 1")
    if args.rehearse < 0 or (args.rehearse and not args.decision_only):
        ap.error("--rehearse needs --decision-only and must be >= 0")
    if args.rehearse_all and not args.rehearse:
        ap.error("--rehearse-all needs --rehearse")
    if args.prefix_weight < 0 or (args.prefix_weight and not args.decision_only):
        ap.error("--prefix-weight needs --decision-only and must be >= 0")
    if args.answer_weight < 0 or (args.answer_weight and not args.decision_only):
        ap.error("--answer-weight needs --decision-only and must be >= 0")
    if args.answer_weight and args.variant in ("no_memory", "policy_side", "raw_retrieval"):
        ap.error("--answer-weight needs a variant whose memory the weaver reads")
    if args.distill_weight < 0 or bool(args.distill_weight) != bool(args.distill_from):
        ap.error("--distill-weight > 0 and --distill-from go together")
    if args.distill_weight and not args.rehearse:
        ap.error("--distill-weight needs --rehearse (it applies to the rehearsal stream)")
    if args.train_only and not args.init:
        ap.error("--train-only needs --init (what else would the frozen part hold?)")
    return args


# The memory path of eq. 3-9: what --train-only memory trains on top of a
# frozen stage-1 VLM and action expert, so that any change in behaviour is
# the memory's (training/notebook/training-recipes-1-19.md, "Seventh recipe").
MEMORY_PREFIXES = ("curator.", "seeker.", "condenser.", "weaver.b_s", "weaver.b_l", "policy_memory.")


def trainable_prefixes(spec):
    """--train-only value -> tuple of prefixes ('' -> None: everything)."""
    if not spec:
        return None
    out = []
    for part in spec.split(","):
        part = part.strip()
        out.extend(MEMORY_PREFIXES if part == "memory" else (part,))
    return tuple(out)


def freeze_except(model, prefixes):
    """requires_grad False on every parameter not under one of prefixes.
    Returns the trainable parameters; refuses a spec that matches none."""
    kept = []
    for name, p in model.named_parameters():
        p.requires_grad_(name.startswith(prefixes))
        if p.requires_grad:
            kept.append(p)
    if not kept:
        raise ValueError(f"--train-only {','.join(prefixes)}: matches no parameter of this variant")
    return kept


def param_groups(model, params, args):
    """AdamW groups: the memory gates (llm.layers.*.self_attn.memory_gate) at gate_lr_scale x lr without weight
    decay (decay would pull them shut), the rest of the LLM at llm_lr_scale x lr, everything else at lr."""
    names = {id(p): n for n, p in model.named_parameters()}
    gates, llm, rest = [], [], []
    for p in params:
        n = names.get(id(p), "")
        (gates if n.endswith(".memory_gate") else llm if n.startswith("llm.") else rest).append(p)
    groups = [dict(params=rest, lr_scale=1.0), dict(params=llm, lr_scale=args.llm_lr_scale),
              dict(params=gates, lr_scale=args.gate_lr_scale, weight_decay=0.0)]
    return [g for g in groups if g["params"]]


def learning_rate(args, it):
    """Linear warmup, then cosine from lr to 0.1 lr over schedule_steps (eq.-free: a standard choice)."""
    if it < args.warmup:
        return args.lr * (it + 1) / args.warmup
    if not args.schedule_steps:
        return args.lr
    p = min(1.0, (it - args.warmup) / max(1, args.schedule_steps - args.warmup))
    return args.lr * (0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * p)))


def choose_stats(args, episodes):
    if args.stats:
        return data.load_statistics(args.stats)
    return data.default_statistics(args.data, episodes)


def init_head(init, name):
    """The state dict of training-only head `name` in an --init state, or
    None: a pretrain.py state keeps each head under its own key (x_t's as
    "readout", z_action's as "readout_z"), a train.py state (a second stage
    on top of a first) all of them in "perception_heads", prefixed."""
    if init.get("perception_heads") is not None:
        sd = {k[len(name) + 1:]: v for k, v in init["perception_heads"].items() if k.startswith(name + ".")}
        return sd or None
    return init.get({"x_t": "readout", "z_action": "readout_z"}.get(name, name))


def export_init_parts(init_model):
    """What a pretrain.py state hands stage 2, for the export note."""
    parts = ["vision towers", "projector"]
    if any(k.startswith("llm.") for k in init_model):
        parts += ["LLM", "weaver"]
    if any(k.startswith("action_expert.") for k in init_model):
        parts.append("action expert")
    return ", ".join(parts[:-1]) + " and " + parts[-1]


def load_teacher(args, cfg, mode):
    """The frozen memory-free teacher of --distill-from: this variant's model with the teacher's weights; every
    weight outside the memory path must come from it."""
    try:
        weights = run_dir.load_init(args.distill_from)["model"]
    except Exception as e:  # a truncated or foreign file, a directory without weights
        raise ValueError(f"--distill-from {args.distill_from}: cannot read: {e}") from e
    teacher = build(cfg, mode, args.seed)
    try:
        missing, _ = teacher.load_state_dict(weights, strict=False)
    except RuntimeError as e:  # shapes of another model
        raise ValueError(f"--distill-from {args.distill_from}: not a policy of this model: {e}") from e
    memory = MEMORY_PREFIXES + ("condenser.",)
    missing = [k for k in missing if not k.startswith(memory) and not k.endswith(".memory_gate")]
    if missing:
        raise ValueError(f"--distill-from {args.distill_from}: no {missing[0]} (not a policy of this model?)")
    return distill.Teacher(teacher)


def save_state(path, model, opt, trainer, it, elapsed, rows, stats, args, ema=None):
    tmp = path + ".tmp"
    readout = trainer.readout.state_dict() if trainer.readout is not None else None
    heads = trainer.perception_heads.state_dict() if trainer.perception_heads is not None else None
    torch.save(dict(model=model.state_dict(), readout=readout, perception_heads=heads, opt=opt.state_dict(),
                    trainer=trainer.state(),
                    iteration=it, elapsed_s=elapsed, rows=rows, stats=stats, args=vars(args),
                    ema=ema.state() if ema is not None else None), tmp)
    os.replace(tmp, path)


def main(argv=None):
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    state_path, state = run_dir.open_run(args, "train.py", FIXED, OPTIONAL)

    try:
        cfg, mode = apply_variant(load_config(args.config), args.variant)
        episodes = data.load_episodes(args.data, cfg.image_size, seed=args.seed)
        if args.tasks:
            keep = set(args.tasks.split(","))
            episodes = [e for e in episodes if e.task in keep]
            if not episodes:
                raise ValueError(f"--tasks {args.tasks}: no such episode in {args.data}")
        decisions = None
        if args.decision_weight != 1.0 or args.decision_only:
            known = [*decision.CANDIDATE_KIND, *decision.RETURN_TO_START]
            only = set(args.decision_tasks.split(",")) if args.decision_tasks else set(known)
            if only - set(known):
                raise ValueError(f"--decision-tasks: {','.join(sorted(only - set(known)))} has no decision step "
                                 f"(known: {','.join(known)})")
            decisions = [decision.decision_steps(e, args.decision_steps) if e.task in only else [] for e in episodes]
            if args.decision_only:
                keep = [i for i, d in enumerate(decisions) if d]
                if not keep:
                    raise ValueError(f"--decision-only: no episode of {args.data} has a decision step "
                                     f"(only {'/'.join(sorted(only))} do here)")
                if not args.rehearse:  # with --rehearse the others are the rehearsal stream's episodes
                    episodes, decisions = [episodes[i] for i in keep], [decisions[i] for i in keep]
                longest = max(d[-1] + 1 for d in decisions if d)
                if longest > args.window:
                    raise ValueError(f"--decision-only: a prefix up to the last decision step is {longest} steps, "
                                     f"--window is {args.window}")
        stats = state["stats"] if state else choose_stats(args, episodes)
        norm = data.Normalizer(stats)
        tok = PromptTokenizer(args.tokenizer, cfg.llm.max_instruction_tokens)
        prompts = [tok.encode(e.instruction) for e in episodes]
    except (OSError, ValueError, KeyError, RuntimeError) as e:
        sys.exit(f"train.py: {type(e).__name__}: {e}")
    # A config that declares the robot's state or an action space (train_policy.py's checkpoints): the chunks in
    # that representation (rotation dims 0) and q_t normalised with the statistics' "state"; else as recorded.
    states = None
    if state_dim(cfg) or cfg.raw.get("action_space"):
        try:
            qs = [action_space.observation_states(e) for e in episodes]
            targets = [norm(action_space.convert_chunks(e.chunks, q[:, :3], action_representation(cfg)))
                       for e, q in zip(episodes, qs)]
            if state_dim(cfg):
                snorm = action_space.StateNormalizer(stats)
                states = [snorm(q) for q in qs]
        except (ValueError, KeyError) as e:
            sys.exit(f"train.py: {type(e).__name__}: {e}")
    else:
        targets = [norm(e.chunks) for e in episodes]
    model = build(cfg, mode, args.seed)
    abar = torch.tensor(alphas_cumprod(cfg.action_expert.train_steps), dtype=torch.float32)
    readout = ActionReadout(cfg) if args.aux_weight > 0 else None
    heads, state_targets, dense_targets = None, None, None
    init_parts = "vision towers and projector"
    try:
        if args.init and state:  # a resumed run: only the export note needs to know what --init held
            init_parts = export_init_parts(run_dir.load_init(args.init)["model"])
        if args.init and not state:
            try:
                init = run_dir.load_init(args.init)
            except Exception as e:  # a truncated or foreign file
                raise ValueError(f"--init {args.init}: cannot read: {e}") from e
            if not isinstance(init, dict) or "model" not in init:
                raise ValueError(f"--init {args.init}: not a training/lab/pretrain.py state")
            missing = [k for k in model.state_dict() if k.startswith(("vision.", "projector.")) and k not in init["model"]]
            if missing:
                raise ValueError(f"--init {args.init}: no {missing[0]} (not a training/lab/pretrain.py state?)")
            model.load_state_dict(init["model"], strict=False)
            init_parts = export_init_parts(init["model"])
        if args.memory_pointer_weight > 0 and args.state_weight <= 0:  # the memory pointer alone
            if any(e.objects is None for e in episodes):
                raise ValueError(f"--memory-pointer-weight needs demos recorded with Step.objects; {args.data} has none")
            heads = torch.nn.ModuleDict({"memory_pointer": perception.GoalPointer(cfg.llm.hidden)})
            if args.init and not state and init_head(init, "memory_pointer") is not None:
                heads["memory_pointer"].load_state_dict(init_head(init, "memory_pointer"))
            grid = cfg.image_size // cfg.vision[0].patch
            dense_targets = [perception.patch_targets(e.objects, e.pixels, cfg.image_size, grid, e.states)
                             for e in episodes]
        if args.state_weight > 0:
            if any(e.states is None for e in episodes):
                raise ValueError(f"--state-weight needs demos recorded with Step.state; {args.data} has none")
            heads = torch.nn.ModuleDict({"x_t": perception.StateReadout(cfg.llm.hidden),
                                         "z_action": perception.StateReadout(cfg.llm.hidden)})
            if args.init and not state:
                if init["args"].get("target", "state") not in ("state", "vlm"):
                    raise ValueError(f"--init {args.init}: its readout regresses {init['args']['target']}, not the state")
                for name in ("x_t", "z_action"):
                    sd = init_head(init, name)
                    if sd is not None:
                        heads[name].load_state_dict(sd)
            state_targets = [perception.targets(e.states) for e in episodes]
            if args.dense_weight > 0:
                if any(e.objects is None for e in episodes):
                    raise ValueError(f"--dense-weight needs demos recorded with Step.objects; {args.data} has none")
                heads["patches"] = perception.PatchReadout(cfg.llm.hidden)
                heads["pointer"] = perception.GoalPointer(cfg.llm.hidden)
                if args.relational_weight > 0:
                    heads["relational"] = relational.Relational(cfg.llm.hidden, cfg.llm.n_action_queries,
                                                                cfg.image_size // cfg.vision[0].patch)
                if args.memory_pointer_weight > 0:
                    heads["memory_pointer"] = perception.GoalPointer(cfg.llm.hidden)
                for name in ("patches", "pointer", "relational", "memory_pointer"):
                    if name not in heads:
                        continue
                    if args.init and not state and init_head(init, name) is not None:
                        heads[name].load_state_dict(init_head(init, name))
                grid = cfg.image_size // cfg.vision[0].patch
                dense_targets = [perception.patch_targets(e.objects, e.pixels, cfg.image_size, grid, e.states)
                                 for e in episodes]
                if args.relational_weight > 0:
                    for d, e in zip(dense_targets, episodes):
                        d["uv"] = relational.uv_targets(e.objects, e.pixels, e.states, cfg.image_size)
        if args.answer_weight > 0:
            if any(e.objects is None for e in episodes):
                raise ValueError(f"--answer-weight needs demos recorded with Step.objects; {args.data} has none")
            heads = heads if heads is not None else torch.nn.ModuleDict()
            heads["answer"] = decision.AnswerHead(cfg.llm.hidden)
            if args.init and not state and init_head(init, "answer") is not None:
                heads["answer"].load_state_dict(init_head(init, "answer"))
        teacher = load_teacher(args, cfg, mode) if args.distill_weight > 0 else None
    except (OSError, ValueError, KeyError, RuntimeError) as e:
        sys.exit(f"train.py: {type(e).__name__}: {e}")
    trainer = Trainer(model, cfg, mode, episodes, prompts, targets, abar, args.window, args.streams,
                      args.repeats, args.p_uncond, args.seed, readout, args.aux_weight, heads, state_targets,
                      args.state_weight, dense_targets, args.dense_weight, args.relational_weight,
                      args.memory_pointer_weight, decisions, args.decision_weight, args.decision_only,
                      args.rehearse, args.prefix_weight, args.rehearse_all, states, args.open_gate_weight,
                      heads["answer"] if heads is not None and "answer" in heads else None, args.answer_weight,
                      teacher, args.distill_weight)
    prefixes = trainable_prefixes(args.train_only)
    try:
        if prefixes is None:
            params = (list(model.parameters()) + (list(readout.parameters()) if readout else []) +
                      (list(heads.parameters()) if heads is not None else []))
        else:  # the training-only heads stay as --init left them: they judge Z_action, not learn it
            params = freeze_except(model, prefixes)
            for extra in (readout, heads):
                if extra is not None:
                    extra.requires_grad_(False)
            for name in ("memory_pointer", "answer"):  # always trained (--init may have started them)
                if heads is not None and name in heads:
                    heads[name].requires_grad_(True)
                    params += list(heads[name].parameters())
    except ValueError as e:
        sys.exit(f"train.py: {e}")
    opt = torch.optim.AdamW(param_groups(model, params, args), lr=args.lr, weight_decay=args.weight_decay)
    it, elapsed0, rows = 0, 0.0, []
    try:
        ema = WeightAverage(model, args.ema) if args.ema else None
    except ValueError as e:
        sys.exit(f"train.py: {e}")
    if state:
        model.load_state_dict(state["model"])
        if ema is not None:
            ema.load(state["ema"])
        if readout is not None:
            readout.load_state_dict(state["readout"])
        if heads is not None:
            heads.load_state_dict(state["perception_heads"])
        opt.load_state_dict(state["opt"])
        trainer.load(state["trainer"])
        it, elapsed0, rows = state["iteration"], state["elapsed_s"], state["rows"]
    n_params = sum(p.numel() for p in model.parameters())
    n_trained = sum(p.numel() for p in params)
    n_steps = sum(len(e) for e in episodes)
    print(f"train.py: variant {args.variant}, {n_params} parameters ({n_trained} trained), "
          f"{len(episodes)} episodes / {n_steps} steps, "
          f"W={args.window} B={args.streams} R={args.repeats}, from iteration {it}", file=sys.stderr, flush=True)

    stop = {"signal": None}

    def on_signal(sig, frame):
        stop["signal"] = sig
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    t_start = time.time()
    last_save = t_start
    bar = Progress(args.steps, args.minutes * 60, it, elapsed0)
    elapsed = elapsed0
    while stop["signal"] is None:
        elapsed = elapsed0 + time.time() - t_start
        if (args.steps and it >= args.steps) or (args.minutes and elapsed >= args.minutes * 60):
            break
        lr = learning_rate(args, it)
        for g in opt.param_groups:
            g["lr"] = lr * g["lr_scale"]
        opt.zero_grad(set_to_none=True)
        loss, n = trainer.iteration(it)
        if not math.isfinite(loss):
            sys.exit(f"train.py: loss is {loss} at iteration {it}")
        torch.nn.utils.clip_grad_norm_(params, args.clip)
        opt.step()
        if ema is not None:
            ema.update(it)
        it += 1
        elapsed = elapsed0 + time.time() - t_start
        rows.append((it, round(elapsed, 2), loss, n, lr))
        bar.update(it, curves.ema([r[2] for r in rows[-200:]])[-1], elapsed)
        if args.answer_weight > 0 and it % 50 == 0:
            acc, acc_open, n_dec = trainer.answer_report()
            gates = [float(torch.tanh(p).abs().max()) for n_, p in model.named_parameters()
                     if n_.endswith(".memory_gate")]
            print(f"train.py: iteration {it}: answer accuracy {acc:.3f} as trained, {acc_open:.3f} with the "
                  f"gates open, over {n_dec} decisions; max |tanh g| {max(gates) if gates else float('nan'):.3f}; "
                  + ", ".join(f"{t} {a:.3f} ({n_t})" for t, (a, n_t) in trainer.answer_by_task().items()),
                  file=sys.stderr, flush=True)
        if args.distill_weight > 0 and it % 50 == 0:
            d, n_d = trainer.distill_report()
            print(f"train.py: iteration {it}: relative distance to the teacher {d:.4f} over {n_d} steps",
                  file=sys.stderr, flush=True)
        if time.time() - last_save >= args.save_every_s:
            save_state(state_path, model, opt, trainer, it, elapsed, rows, stats, args, ema)
            last_save = time.time()
    bar.update(it, curves.ema([r[2] for r in rows[-200:]])[-1] if rows else float("nan"), elapsed, force=True)
    bar.close()
    for s, h in old.items():
        signal.signal(s, h)
    save_state(state_path, model, opt, trainer, it, elapsed, rows, stats, args, ema)
    curves.write_csv(os.path.join(args.out, "loss.csv"), rows)
    if rows:
        curves.plot([(args.variant, rows)], os.path.join(args.out, "loss.png"),
                    title=f"{args.variant}: diffusion eps-MSE ({args.data})")
    run = dict(args=vars(args), iterations=it, elapsed_s=round(elapsed, 1), parameters=n_params,
               trained_parameters=n_trained,
               s_per_iteration=round(elapsed / it, 3) if it else None,
               final_loss_ema=curves.ema([r[2] for r in rows])[-1] if rows else None,
               interrupted=stop["signal"] is not None)
    if not args.no_export and it:
        ckpt = os.path.join(args.out, "checkpoint")
        note = (f"TRAINED variant {args.variant}: {it} iterations (W={args.window}, B={args.streams}, "
                f"R={args.repeats}), {elapsed / 60:.1f} min on CPU, on {args.data} "
                f"({len(episodes)} episodes); final loss EMA {run['final_loss_ema']:.4f}" +
                (f"; {init_parts} initialised from {args.init}" if args.init else "") +
                (f"; perception heads weight {args.state_weight}" if args.state_weight else "") +
                (f"; dense heads weight {args.dense_weight}" if args.dense_weight else "") +
                (f"; relational heads weight {args.relational_weight}" if args.relational_weight else "") +
                (f"; decision steps weight {args.decision_weight}" if args.decision_weight != 1.0 else "") +
                ("; decision steps only" if args.decision_only else "") +
                (f"; rehearsal stream of {args.rehearse}-step windows" if args.rehearse else "") +
                (" over every episode" if args.rehearse_all else "") +
                (f"; the prefix's other steps weight {args.prefix_weight}" if args.prefix_weight else "") +
                (f"; trained only {args.train_only} ({n_trained} parameters), the rest frozen at --init"
                 if args.train_only else ""))
        note += f"; the EMA ({args.ema}) of the weights" if ema is not None else ""
        with ema.applied() if ema is not None else contextlib.nullcontext():
            export.export(model, cfg, mode, args.variant, ckpt, args.tokenizer, stats, args.export_dtype, note,
                          dict(iterations=it, data=args.data))
            loaded = export.check_roundtrip(model, os.path.join(ckpt, "model.safetensors"))
            e0 = episodes[0]
            probe = lambda m: m.action_expert(targets[0][0], 50, m.weaver(m.llm, prompts[0],
                                              m.projector(torch.cat([v(e0.images[0]) for v in m.vision], -1))))
            run["export"] = dict(dir=ckpt, dtype=args.export_dtype, ema=args.ema,
                                 probe_max_abs_error=export.half_precision_error(model, loaded, probe))
        print(f"train.py: exported {ckpt} ({args.export_dtype}; probe eps max |err| vs fp32 "
              f"{run['export']['probe_max_abs_error']:.2e})", file=sys.stderr)
    with open(os.path.join(args.out, "run.json"), "w") as f:
        json.dump(run, f, indent=2)
    print(f"train.py: {it} iterations, {elapsed / 60:.1f} min, "
          f"{run['s_per_iteration']} s/it, loss EMA {run['final_loss_ema']}", file=sys.stderr)
    return 130 if stop["signal"] is not None else 0


if __name__ == "__main__":
    sys.exit(main())
