#!/usr/bin/env python3
"""Closed-loop results as the paper's Tables 3 and 4 (training/notebook/results-recipes-1-19.md).

Reads lamem-eval's JSON (--out) for each variant and prints markdown:
success per task with its 95% Wilson interval, the mean over the memory tasks
and over the control tasks, and the difference to the full model on the same
seeds. Every variant must have been evaluated on the same tasks, seeds and
episode count (checked), so the comparison is paired.

  training/lab/results_table.py expert=runs/eval/expert.json full=runs/eval/full.json \
      no_memory=runs/eval/no_memory.json ... [--policy model] > table.md

The left side of '=' is the row label (a variant name from
lamem_train/variants.py gets the paper's name); a JSON holding several
policies is read at --policy, except the label "expert", read at "expert".
A row evaluated in several runs on disjoint tasks is LABEL=a.json+b.json: the
files must share the checkpoint, the seed base and the execution (checked),
so the row is one paired evaluation split over processes. Standard library only.
"""

import argparse
import json
import math
import sys

PAPER_NAMES = {
    "expert": "Scripted expert (ceiling)",
    "no_memory": "w/o Dual Memory",
    "no_short": "w/o Short-term Memory",
    "no_long": "w/o Long-term Memory",
    "full": "LaMem-VLA (full)",
    "policy_side": "Policy-side Memory",
    "raw_retrieval": "Raw Retrieval Conditioning",
}


TASK_ORDER = ["pick_place", "stack", "restore", "sequence", "hidden", "count", "cue"]


def wilson(k, n, z=1.959964):
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def load(label, path, policy):
    """One row: a file, or several joined by '+' (disjoint tasks, same checkpoint and protocol)."""
    paths = path.split("+")
    row = load_one(label, paths[0], policy)
    for p in paths[1:]:
        part = load_one(label, p, policy)
        if any(part[k] != row[k] for k in ("seed_base", "execution", "checkpoint")):
            sys.exit(f"{label}: {p} has another seed base, execution or checkpoint than {paths[0]}: "
                     "not one evaluation")
        twice = sorted(set(part["tasks"]) & set(row["tasks"]))
        if twice:
            sys.exit(f"{label}: {p} evaluates {', '.join(twice)} again")
        row["tasks"].update(part["tasks"])
        row["seeds"].update(part["seeds"])
    return row


def load_one(label, path, policy):
    with open(path) as f:
        j = json.load(f)
    key = "expert" if label == "expert" else policy
    if key not in j["policies"]:
        sys.exit(f"{path}: no policy {key!r} (has {', '.join(j['policies'])})")
    tasks = j["policies"][key]["tasks"]
    seeds = {t: [e["seed"] for e in v["episodes_detail"]] for t, v in tasks.items()}
    execution = j["execution"]
    if execution == "ensemble":  # files from before ensemble_chunks was recorded used 16
        execution = f"ensemble of the newest {j.get('ensemble_chunks', 16)} chunks"
    if j.get("handoff"):  # lamem-eval --handoff: another protocol, never paired with the ordinary one
        execution += "; the expert drives until the memory decision is ahead (--handoff)"
    return {"tasks": tasks, "seeds": seeds, "seed_base": j["seed_base"], "execution": execution,
            "checkpoint": j["policies"][key].get("checkpoint", "")}


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", help="LABEL=eval.json")
    ap.add_argument("--policy", default="model")
    a = ap.parse_args(argv)
    rows = []
    for spec in a.runs:
        label, _, path = spec.partition("=")
        if not path:
            sys.exit(f"expected LABEL=PATH, got {spec!r}")
        rows.append((label, load(label, path, a.policy)))
    ref = rows[0][1]
    # docs/TABLETOP.md's order (control tasks first); JSON objects come sorted by name.
    tasks = sorted(ref["tasks"], key=lambda t: (TASK_ORDER.index(t) if t in TASK_ORDER else len(TASK_ORDER), t))
    # Rows are paired: the same tasks and seeds, and every model row executed
    # alike (the expert's row is the ceiling, whatever its execution).
    models = [(label, r) for label, r in rows if label != "expert"]
    for label, r in rows[1:]:
        if sorted(r["tasks"]) != sorted(tasks) or r["seeds"] != ref["seeds"]:
            sys.exit(f"{label}: tasks or seeds differ from {rows[0][0]}: not a paired comparison")
    for label, r in models[1:]:
        if r["execution"] != models[0][1]["execution"]:
            sys.exit(f"{label}: execution differs from {models[0][0]}: not a paired comparison")
    memory = [t for t in tasks if ref["tasks"][t]["memory_task"]]
    control = [t for t in tasks if not ref["tasks"][t]["memory_task"]]
    full = dict(rows).get("full")

    def group(r, ts):
        k = sum(r["tasks"][t]["successes"] for t in ts)
        n = sum(r["tasks"][t]["episodes"] for t in ts)
        return k, n

    head = ["variant"] + [f"{t}{' (M)' if t in memory else ''}" for t in tasks] + ["memory avg", "control avg"]
    if full:
        head += ["memory vs full", "control vs full"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for label, r in rows:
        cells = [PAPER_NAMES.get(label, label)]
        for t in tasks:
            v = r["tasks"][t]
            lo, hi = v["ci95"]
            cells.append(f"{100 * v['rate']:.0f} [{100 * lo:.0f}, {100 * hi:.0f}]")
        for ts in (memory, control):
            k, n = group(r, ts)
            lo, hi = wilson(k, n)
            cells.append(f"**{100 * k / n:.1f}** [{100 * lo:.0f}, {100 * hi:.0f}]" if n else "-")
        if full:
            for ts in (memory, control):
                k, n = group(r, ts)
                kf, nf = group(full, ts)
                cells.append("-" if label == "full" or not n else f"{100 * (k / n - kf / nf):+.1f}")
        print("| " + " | ".join(cells) + " |")
    n_ep = ref["tasks"][tasks[0]]["episodes"]
    print(f"\nSuccess in % over {n_ep} episodes per task (seeds {ref['seed_base']}..{ref['seed_base'] + n_ep - 1}, "
          f"the same for every row), 95% Wilson interval in brackets; (M) = memory task; "
          f"execution: {(models[0][1] if models else ref)['execution']}.")
    if all("mean_reach_cm" in r["tasks"][t] for _, r in rows for t in tasks):
        partial_table(rows, tasks, memory)
    if memory and all("outcome" in e for _, r in rows for t in memory for e in r["tasks"][t]["episodes_detail"]):
        outcome_table(rows, memory)
    decided = [t for t in tasks if all("chosen" in r["tasks"][t] for _, r in rows)]
    if decided:
        decision_table(rows, decided)


def right_wrong_table(rows, tasks, head, last, counts, note):
    """One row per variant: per task "right / wrong / neither" from
    counts(task result) -> (right, wrong, episodes), then right over
    right + wrong pooled over the tasks, with its 95% Wilson interval."""
    print("\n| variant | " + " | ".join(head(t) for t in tasks) + f" | {last} |")
    print("|" + "---|" * (len(tasks) + 2))
    for label, r in rows:
        cells, right, either = [PAPER_NAMES.get(label, label)], 0, 0
        for t in tasks:
            k, f, n = counts(r["tasks"][t])
            right, either = right + k, either + k + f
            cells.append(f"{k} / {f} / {n - k - f}")
        lo, hi = wilson(right, either)
        cells.append(f"{right}/{either} = {100 * right / either:.0f} [{100 * lo:.0f}, {100 * hi:.0f}] %" if either else "-")
        print("| " + " | ".join(cells) + " |")
    print("\n" + note)


def decision_table(rows, tasks):
    """The memory decision read off closed loop (services/tabletop/progress.h):
    per task the episodes whose fingertip first came down on the right
    look-alike / a wrong one / none, and the pooled right share of those
    that chose. Chance is one in three (three look-alikes)."""
    right_wrong_table(rows, tasks, lambda t: f"{t}: chose right / wrong / none", "right of chosen",
                      lambda v: (v["chosen"]["right"], v["chosen"]["wrong"], v["episodes"]),
                      "The look-alike (cue's bowl, hidden's cup) the fingertip first came down on once the decision was "
                      "ahead; the last column pools the tasks, with its 95% Wilson interval; chance is 33 %.")


def outcome_table(rows, memory):
    """How the memory tasks' episodes ended: right (success), wrong (the
    task's failure: a wrong choice committed, e.g. the block in another bowl,
    another cup lifted, a press out of order or too many) or out of steps.
    Right among the committed is the closed-loop decision, whatever the
    share of episodes that get far enough to commit."""
    def counts(v):
        ends = [e["outcome"] for e in v["episodes_detail"]]
        return ends.count("success"), ends.count("failure"), len(ends)
    right_wrong_table(rows, memory, lambda t: f"{t} (M)", "right of committed, memory tasks", counts,
                      "Episodes per memory task that ended right / wrong (the task's failure outcome: a wrong choice "
                      "committed) / out of steps; the last column pools the memory tasks, with its 95% Wilson interval.")


def partial_table(rows, tasks, memory):
    """Partial credit (services/tabletop/progress.h): per task, the mean
    closest horizontal approach of the fingertip to the first subgoal's
    object, and how many episodes grasped it (buttons are pressed, not
    grasped: '-')."""
    head = ["variant"] + [f"{t}{' (M)' if t in memory else ''}" for t in tasks]
    print("\n| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for label, r in rows:
        cells = [PAPER_NAMES.get(label, label)]
        for t in tasks:
            v = r["tasks"][t]
            g = f", {v['grasped_goal']}/{v['graspable_episodes']}" if v.get("graspable_episodes") else ""
            start = f"{v['mean_start_cm']:.1f} -> " if "mean_start_cm" in v else ""
            cells.append(f"{start}{v['mean_reach_cm']:.1f} cm{g}")
        print("| " + " | ".join(cells) + " |")
    print("\nFirst subgoal (the object the scripted expert goes to first): the fingertip's horizontal distance to it "
          "when the episode starts -> its closest approach, means over episodes, and the episodes in which it was "
          "grasped.")


if __name__ == "__main__":
    main(sys.argv[1:])
