#!/usr/bin/env python3
"""results_table.py on hand-made lamem-eval files: the success table is
paired (different seeds are refused) and the memory tasks' outcomes are
counted right / wrong / out of steps, pooled over the committed episodes;
the decision readout is pooled over the episodes that chose, --handoff
runs never pair with ordinary ones, and a row may join runs on disjoint tasks.
Standard library only (no torch), so it runs wherever python3 does."""

import io
import json
import os
import sys
import tempfile
import unittest
from contextlib import redirect_stdout

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "lab"))
import results_table  # noqa: E402


def eval_file(path, outcomes, seeds=None, chosen=None, handoff=False, checkpoint="x"):
    """A lamem-eval JSON with one policy "model"; outcomes: task -> list of
    "success" / "failure" / "out of steps" (pick_place is a control task);
    chosen: task -> (right, wrong) counts of the decision readout."""
    tasks = {}
    for t, ends in outcomes.items():
        k = ends.count("success")
        tasks[t] = {"memory_task": t != "pick_place", "episodes": len(ends), "successes": k,
                    "rate": k / len(ends), "ci95": list(results_table.wilson(k, len(ends))),
                    "episodes_detail": [{"seed": (seeds or range(len(ends)))[i], "outcome": e,
                                         "success": e == "success"} for i, e in enumerate(ends)]}
        if chosen and t in chosen:
            tasks[t]["chosen"] = {"right": chosen[t][0], "wrong": chosen[t][1]}
    with open(path, "w") as f:
        json.dump({"seed_base": 0, "execution": "ensemble of the newest 2 chunks", "handoff": handoff,
                   "policies": {"model": {"checkpoint": checkpoint, "tasks": tasks}}}, f)
    return path


class ResultsTableTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()

    def tearDown(self):
        self.dir.cleanup()

    def table(self, *specs):
        out = io.StringIO()
        with redirect_stdout(out):
            results_table.main(list(specs))
        return out.getvalue()

    def test_outcomes_count_right_wrong_and_out_of_steps(self):
        d = self.dir.name
        full = eval_file(os.path.join(d, "full.json"), {
            "pick_place": ["success", "out of steps", "out of steps", "out of steps"],
            "cue": ["success", "success", "failure", "out of steps"],
            "hidden": ["failure", "out of steps", "out of steps", "success"]})
        none = eval_file(os.path.join(d, "none.json"), {
            "pick_place": ["out of steps"] * 4,
            "cue": ["failure", "failure", "out of steps", "out of steps"],
            "hidden": ["out of steps"] * 4})
        text = self.table(f"full={full}", f"no_memory={none}")
        self.assertIn("| LaMem-VLA (full) | 1 / 1 / 2 | 2 / 1 / 1 | 3/5 = 60 [", text)   # hidden, then cue
        self.assertIn("| w/o Dual Memory | 0 / 0 / 4 | 0 / 2 / 2 | 0/2 = 0 [", text)
        self.assertIn("**37.5**", text)  # full's memory average: 3 of 8
        self.assertIn("| -37.5 | -25.0 |", text)  # w/o Dual Memory against full: memory 0 vs 3 of 8, control 0 vs 1 of 4

    def test_different_seeds_are_not_a_paired_comparison(self):
        d = self.dir.name
        a = eval_file(os.path.join(d, "a.json"), {"cue": ["success", "failure"]})
        b = eval_file(os.path.join(d, "b.json"), {"cue": ["success", "failure"]}, seeds=[5, 6])
        with self.assertRaises(SystemExit) as e:
            self.table(f"full={a}", f"no_memory={b}")
        self.assertIn("not a paired comparison", str(e.exception))

    def test_the_decision_readout_pools_right_of_chosen(self):
        d = self.dir.name
        ends = ["success", "failure", "out of steps", "out of steps"]
        full = eval_file(os.path.join(d, "full.json"), {"cue": ends, "hidden": ends},
                         chosen={"cue": (3, 1), "hidden": (1, 1)}, handoff=True)
        none = eval_file(os.path.join(d, "none.json"), {"cue": ends, "hidden": ends},
                         chosen={"cue": (1, 2), "hidden": (0, 0)}, handoff=True)
        text = self.table(f"full={full}", f"no_memory={none}")
        self.assertIn("| LaMem-VLA (full) | 1 / 1 / 2 | 3 / 1 / 0 | 4/6 = 67 [", text)  # hidden, then cue
        self.assertIn("| w/o Dual Memory | 0 / 0 / 4 | 1 / 2 / 1 | 1/3 = 33 [", text)
        self.assertIn("(--handoff)", text)

    def test_handoff_and_ordinary_runs_are_not_paired(self):
        d = self.dir.name
        a = eval_file(os.path.join(d, "a.json"), {"cue": ["success", "failure"]}, handoff=True)
        b = eval_file(os.path.join(d, "b.json"), {"cue": ["success", "failure"]})
        with self.assertRaises(SystemExit) as e:
            self.table(f"full={a}", f"no_memory={b}")
        self.assertIn("execution differs", str(e.exception))

    def test_a_row_joins_runs_on_disjoint_tasks(self):
        d = self.dir.name
        full = eval_file(os.path.join(d, "full.json"), {"pick_place": ["success", "out of steps"],
                                                        "cue": ["success", "success"]})
        a = eval_file(os.path.join(d, "a.json"), {"pick_place": ["out of steps", "out of steps"]})
        b = eval_file(os.path.join(d, "b.json"), {"cue": ["success", "failure"]})
        text = self.table(f"full={full}", f"no_memory={a}+{b}")
        self.assertIn("| w/o Dual Memory | 0 [", text)  # pick_place from a.json
        self.assertIn("| -50.0 | -50.0 |", text)       # cue from b.json: 1 of 2 against 2 of 2
        with self.assertRaises(SystemExit) as e:         # a task twice is two evaluations, not one
            self.table(f"full={full}", f"no_memory={a}+{b}+{b}")
        self.assertIn("evaluates cue again", str(e.exception))
        h = eval_file(os.path.join(d, "h.json"), {"cue": ["success", "failure"]}, handoff=True)
        c = eval_file(os.path.join(d, "c.json"), {"cue": ["success", "failure"]}, checkpoint="y")
        for other in (h, c):                             # another protocol, another model
            with self.assertRaises(SystemExit) as e:
                self.table(f"full={full}", f"no_memory={a}+{other}")
            self.assertIn("not one evaluation", str(e.exception))


if __name__ == "__main__":
    unittest.main(verbosity=2)
