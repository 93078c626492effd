#!/usr/bin/python3
"""Tests of the per-frame policy stage (training/train_policy.py) and of the
state / action-space conversions it trains on (lamem_train/action_space.py):

  * absolute targets are the recorded fingertip plus the summed, clamped
    deltas (the kinematics' rule), rotation dims 0 in both representations;
  * the state rebuilt from Step.state / Step.objects equals what the C++
    tabletop records as Step.observation_state (services/tabletop/world.h);
  * a CLI run on a small recording (lamem-record) writes state.pt and run.json;
    resuming (2 iterations, then --resume to 3) gives bit-identical weights to
    an uninterrupted 3-iteration run; --export writes a checkpoint that
    declares the state and the absolute action space, whose statistics carry
    the state's mean / std, and that the C++ engine runs closed loop
    (lamem-eval --inprocess) without errors; a next stage starts from that
    checkpoint directory; train.py (the memory stage, memory on) trains from it
    on q_t and absolute targets, and the engine runs its export too.

Usage: train_policy_test.py --record build/bin/lamem-record --eval build/bin/lamem-eval
(exit 77 = skipped: no torch)
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
TRAINING = os.path.dirname(HERE)
ROOT = os.path.dirname(TRAINING)
sys.path.insert(0, TRAINING)
BIN = {}

from lamem_train import runtime_env  # noqa: E402

if __name__ == "__main__":
    runtime_env.ensure()

try:
    import torch
except ImportError:
    print("skipped: /usr/bin/python3 has no torch")
    sys.exit(77)

from lamem_train import action_space, data  # noqa: E402


class Conversions(unittest.TestCase):
    def test_absolute_is_the_fingertip_plus_the_clamped_deltas(self):
        chunks = torch.zeros(1, 16, 7)
        chunks[0, :, 0] = 0.02
        chunks[0, 0, 1] = 0.08           # clamped to 5 cm
        chunks[0, :, 3:6] = 0.3          # rotations: dropped
        chunks[0, :, 6] = 1.0
        tips = torch.tensor([[0.25, 0.0, 0.1]])
        a = action_space.convert_chunks(chunks, tips, "absolute")
        self.assertAlmostEqual(float(a[0, 0, 0]), 0.27, places=6)
        self.assertAlmostEqual(float(a[0, 0, 1]), 0.05, places=6)
        self.assertAlmostEqual(float(a[0, 2, 0]), 0.3, places=6)   # workspace edge |x| <= 0.3
        self.assertAlmostEqual(float(a[0, 15, 0]), 0.3, places=6)
        self.assertTrue(torch.all(a[..., 3:6] == 0))
        self.assertTrue(torch.all(a[..., 6] == 1))
        d = action_space.convert_chunks(chunks, tips, "delta")
        self.assertTrue(torch.all(d[..., 3:6] == 0))
        self.assertTrue(torch.equal(d[..., :3], chunks[..., :3]))
        with self.assertRaises(ValueError):
            action_space.convert_chunks(chunks, tips, "velocity")

    def test_gripper_widths(self):
        self.assertAlmostEqual(action_space.gripper_width(True, 0.0), 0.056)
        self.assertAlmostEqual(action_space.gripper_width(False, 0.0), 0.024)
        self.assertAlmostEqual(action_space.gripper_width(False, 0.04), 0.048)
        self.assertAlmostEqual(action_space.gripper_width(False, 0.065), 0.056)


class Cli(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.data = os.path.join(cls.tmp.name, "demos")
        subprocess.run([BIN["record"], "--out", cls.data, "--episodes", "2", "--seed", "0", "--tasks",
                        "pick_place,stack", "--raw"], check=True, capture_output=True)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def run_stage(self, out, steps, resume=False, init=None):
        cmd = [sys.executable, os.path.join(TRAINING, "train_policy.py"), "--data", self.data, "--out", out,
               *(["--init", init] if init else []),
               "--steps", str(steps), "--batch", "4", "--repeats", "2", "--warmup", "2", "--threads", "1",
               "--val", self.data, "--val-every", "100"]
        r = subprocess.run(cmd + (["--resume"] if resume else []), capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])

    def test_recorded_state_matches_the_rebuilt_one(self):
        eps = data.load_episodes(self.data, 112)
        for e in eps:
            self.assertIsNotNone(e.obs_states, "lamem-record writes Step.observation_state")
            rebuilt = action_space.rebuild_state(e.states, e.objects)
            self.assertTrue(torch.allclose(rebuilt, e.obs_states, atol=1e-6), e.task)
        widths = torch.cat([e.obs_states[:, 3] for e in eps])
        self.assertTrue(bool((widths == torch.tensor(0.048)).any()), "a held block shows in the width")

    def test_resume_export_and_engine(self):
        a, b = os.path.join(self.tmp.name, "a"), os.path.join(self.tmp.name, "b")
        self.run_stage(a, 3)
        self.run_stage(b, 2)
        self.run_stage(b, 3, resume=True)
        sa, sb = torch.load(os.path.join(a, "state.pt")), torch.load(os.path.join(b, "state.pt"))
        self.assertEqual(sa["iteration"], 3)
        self.assertEqual(sb["iteration"], 3)
        for k in sa["ema"]:
            self.assertTrue(torch.equal(sa["ema"][k], sb["ema"][k]), k)
        with open(os.path.join(a, "run.json")) as f:
            self.assertIn("row0_cm", json.load(f)["val"])
        ckpt = os.path.join(self.tmp.name, "ckpt")
        r = subprocess.run([sys.executable, os.path.join(TRAINING, "train_policy.py"), "--data", self.data,
                            "--out", a, "--export", ckpt], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        with open(os.path.join(ckpt, "config.json")) as f:
            cfg = json.load(f)
        self.assertEqual(cfg["state"]["names"], action_space.TABLETOP_STATE["names"])
        self.assertEqual(cfg["action_space"]["representation"], "absolute")
        with open(os.path.join(ckpt, "dataset_statistics.json")) as f:
            st = next(iter(json.load(f).values()))
        self.assertEqual(len(st["state"]["mean"]), 4)
        self.assertTrue(all(s > 0 for s in st["state"]["std"]))
        self.assertTrue(os.path.exists(os.path.join(a, "stage.pt")))
        # The next stage starts from the exported checkpoint directory itself: its first EMA equals the export.
        c = os.path.join(self.tmp.name, "c")
        self.run_stage(c, 1, init=ckpt)
        from lamem_ref.safetensors_io import load_file
        shipped = load_file(os.path.join(ckpt, "model.safetensors"))
        start = torch.load(os.path.join(c, "state.pt"))
        self.assertIn("state_projector.weight", start["ema"])
        drift = max(float((start["ema"][k] - shipped[k]).abs().max()) for k in start["ema"])
        self.assertLess(drift, 0.05, "one step of EMA away from the checkpoint it started from")
        self.memory_stage_runs_on(ckpt)
        out = os.path.join(self.tmp.name, "eval.json")
        r = subprocess.run([BIN["eval"], "--inprocess", "--checkpoint", ckpt, "--policies", "model", "--episodes", "1",
                            "--tasks", "pick_place", "--out", out], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stdout[-2000:] + r.stderr[-2000:])
        with open(out) as f:
            ep = json.load(f)["policies"]["model"]["tasks"]["pick_place"]["episodes_detail"][0]
        self.assertTrue(ep["completed"], ep)
        self.assertEqual(ep["errors"], 0, "the engine ran the exported checkpoint without service errors")
        self.assertGreater(ep["env_steps"], 0)

    def test_train_only_keeps_the_rest_and_the_given_statistics(self):
        """--train-only action_expert from the per-frame checkpoint with its --stats: only the action expert
        moves, the statistics are that checkpoint's, and training/lab/graft.py puts that part onto another."""
        default = os.path.join(ROOT, "checkpoints", "tiny-tabletop-no-memory")
        stats = os.path.join(default, "dataset_statistics.json")
        out = os.path.join(self.tmp.name, "dit_only")
        base = [sys.executable, os.path.join(TRAINING, "train_policy.py"), "--data", self.data, "--out", out,
                "--init", default, "--stats", stats, "--tokenizer", os.path.join(default, "tokenizer.model"),
                "--steps", "2", "--batch", "4", "--repeats", "2", "--warmup", "1", "--threads", "1"]
        r = subprocess.run(base + ["--train-only", "action_expert,memory"], capture_output=True, text=True)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("--train-only: memory is not one of", r.stderr)
        r = subprocess.run(base + ["--train-only", "action_expert"], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        st = torch.load(os.path.join(out, "state.pt"))
        self.assertTrue(st["ema"] and all(k.startswith("action_expert.") for k in st["ema"]), sorted(st["ema"])[:3])
        self.assertEqual(st["stats"], data.load_statistics(stats))
        from lamem_ref.safetensors_io import load_file
        shipped = load_file(os.path.join(default, "model.safetensors"))
        moved = [k for k in shipped if not torch.equal(st["model"][k].float(), shipped[k])]
        self.assertTrue(moved, "two steps moved something")
        self.assertTrue(all(k.startswith("action_expert.") for k in moved), moved[:3])
        ckpt = os.path.join(self.tmp.name, "dit_only_ckpt")
        r = subprocess.run(base[:6] + base[8:12] + ["--export", ckpt], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        grafted = os.path.join(self.tmp.name, "grafted")
        graft = [sys.executable, os.path.join(TRAINING, "lab", "graft.py"), "--into", default, "--from", ckpt,
                 "--part", "action_expert", "--out", grafted]
        r = subprocess.run(graft, capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        g, c = load_file(os.path.join(grafted, "model.safetensors")), load_file(os.path.join(ckpt, "model.safetensors"))
        self.assertEqual(set(g), set(shipped))
        for k in g:
            self.assertTrue(torch.equal(g[k], c[k] if k.startswith("action_expert.") else shipped[k]), k)
        # A donor normalised otherwise (the recording's own statistics) is refused.
        r = subprocess.run(graft[:5] + [self.data] + graft[6:9] + [os.path.join(self.tmp.name, "refused")],
                           capture_output=True, text=True)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("differ", r.stderr)

    def test_fit_expert_replaces_only_the_action_expert(self):
        """training/fit_expert.py: the checkpoint's own conditions cached per source, the DiT alone trained
        with an EMA; the written checkpoint differs from its input in action_expert.* only; cached conditions of
        another checkpoint are refused."""
        default = os.path.join(ROOT, "checkpoints", "tiny-tabletop")
        out = os.path.join(self.tmp.name, "fit")
        cmd = [sys.executable, os.path.join(TRAINING, "fit_expert.py"), "--checkpoint", default, "--data",
               self.data, "--out", out, "--steps", "2", "--batch", "4", "--repeats", "2", "--warmup", "1",
               "--threads", "1"]
        r = subprocess.run(cmd, capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        from lamem_ref.safetensors_io import load_file
        shipped = load_file(os.path.join(default, "model.safetensors"))
        fitted = load_file(os.path.join(out, "checkpoint", "model.safetensors"))
        self.assertEqual(set(fitted), set(shipped))
        moved = [k for k in shipped if not torch.equal(fitted[k], shipped[k])]
        self.assertTrue(moved, "two steps moved the action expert")
        self.assertTrue(all(k.startswith("action_expert.") for k in moved), moved[:3])
        with open(os.path.join(out, "run.json")) as f:
            run = json.load(f)
        eps = data.load_episodes(self.data, 112)
        self.assertEqual(run["steps"], sum(int((~e.in_intro).sum()) for e in eps), "every non-intro step")
        # The fitted checkpoint has its input's conditions: a next fit reuses the cached ones as they are.
        cached = os.path.join(out, "features")
        before = {f: os.path.getmtime(os.path.join(cached, f)) for f in os.listdir(cached)}
        again = os.path.join(self.tmp.name, "fit_again")
        r = subprocess.run(cmd[:3] + [os.path.join(out, "checkpoint")] + cmd[4:7] + [again] + cmd[8:] +
                           ["--features", cached], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        self.assertEqual(before, {f: os.path.getmtime(os.path.join(cached, f)) for f in os.listdir(cached)})
        # Another normalisation of the state gives other conditions: the cache is refused.
        other = os.path.join(self.tmp.name, "other_ckpt")
        shutil.copytree(default, other)
        with open(os.path.join(other, "dataset_statistics.json")) as f:
            st = json.load(f)
        next(iter(st.values()))["state"]["mean"][0] += 0.01
        with open(os.path.join(other, "dataset_statistics.json"), "w") as f:
            json.dump(st, f)
        r = subprocess.run(cmd[:3] + [other] + cmd[4:] + ["--resume"], capture_output=True, text=True)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("conditions of", r.stderr)

    def memory_stage_runs_on(self, ckpt):
        """train.py (the memory stage) from the exported per-frame checkpoint, memory on (the paper's L = 16,
        K = 8, weaver): it trains on q_t and absolute targets, and the engine runs its export with the vaults."""
        with open(os.path.join(ckpt, "config.json")) as f:
            cfg = json.load(f)
        cfg["memory"].update(use_short=True, use_long=True, consumer="weaver", capacity=16, top_k=8)
        cfg_path = os.path.join(self.tmp.name, "memory_config.json")
        with open(cfg_path, "w") as f:
            json.dump(cfg, f)
        run = os.path.join(self.tmp.name, "memory_stage")
        r = subprocess.run([sys.executable, os.path.join(TRAINING, "train.py"), "--data", self.data, "--config",
                            cfg_path, "--variant", "full", "--steps", "1", "--window", "3", "--init", ckpt, "--stats",
                            os.path.join(ckpt, "dataset_statistics.json"), "--out", run],
                           capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        with open(os.path.join(run, "checkpoint", "config.json")) as f:
            exported = json.load(f)
        self.assertEqual(exported["action_space"]["representation"], "absolute")
        self.assertTrue(exported["memory"]["use_short"] and exported["memory"]["use_long"])
        out = os.path.join(self.tmp.name, "memory_eval.json")
        r = subprocess.run([BIN["eval"], "--inprocess", "--checkpoint", os.path.join(run, "checkpoint"), "--policies",
                            "model", "--episodes", "1", "--tasks", "stack", "--out", out], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stdout[-2000:] + r.stderr[-2000:])
        with open(out) as f:
            ep = json.load(f)["policies"]["model"]["tasks"]["stack"]["episodes_detail"][0]
        self.assertEqual(ep["errors"], 0)
        self.assertGreater(ep["env_steps"], 0)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--record", required=True)
    ap.add_argument("--eval", required=True)
    args, rest = ap.parse_known_args()
    BIN.update(record=args.record, eval=args.eval)
    unittest.main(argv=[sys.argv[0]] + rest)
