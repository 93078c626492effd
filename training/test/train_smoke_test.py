#!/usr/bin/python3
"""Smoke test of the training pipeline (training/notebook/training-recipes-1-19.md):

  * gradients reach curator.* (C_s) only through the unrolled vaults: with a
    window of 3 steps every curator parameter gets a non-zero gradient; with
    a window of 1 (vaults detached after every step) none does;
  * GradVault merges average values, so both merged units get half the
    gradient, and each unit's per-step weights rebuild its value;
  * train.py --tasks trains on the named tasks only and refuses a name with
    no episode; --memory-pointer-weight adds its trained head and its loss; memory_probe.py's bookkeeping (intro share, goal object,
    pointer head from either kind of training state); answer_probe.py's
    linear probe reads a linearly coded answer and not noise; the
    distillation term (distill.py) is linear in its weight, applies to the
    rehearsed control episodes only, and leaves the teacher without a graph;
  * a 2-iteration CLI training run writes loss.csv / loss.png / run.json and
    a checkpoint directory that the C++ engine loads and runs
    (lamem-sim --inprocess --checkpoint <exported> --episodes 1 --steps 3);
  * resuming (1 iteration, then --resume to 2) gives bit-identical weights
    to an uninterrupted 2-iteration run;
  * the Table-4 ablations export config.json with memory.consumer =
    policy_side / raw_retrieval, which lamem-sim runs in the C++ engine;
    export_run.py and `train.py --resume` of a finished run re-export them;
  * perception pretraining (pretrain.py) writes a state whose towers,
    projector and readout train.py --init takes over unchanged (lr 0),
    and the perception heads add exactly their weighted loss;
  * the open-loop evaluator loads both kinds of export, and its sampler
    equals the reference DDIM sampler exactly when there are no extra tokens.

Usage: train_smoke_test.py [--sim build/bin/lamem-sim]   (exit 77 = skipped: no torch)
"""

import argparse
import dataclasses
import json
import math
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
TRAINING = os.path.dirname(HERE)
LAB = os.path.join(TRAINING, "lab")  # earlier stages and probes
ROOT = os.path.dirname(TRAINING)
sys.path.insert(0, TRAINING)
sys.path.insert(0, LAB)
SIM = None

from lamem_train import runtime_env  # noqa: E402

if __name__ == "__main__":
    runtime_env.ensure()  # OpenBLAS + malloc settings, as train.py (re-executes once)

try:
    import torch
except ImportError:
    print("skipped: /usr/bin/python3 has no torch")
    sys.exit(77)

from lamem_ref.action_expert import alphas_cumprod, ddim_sample  # noqa: E402
from lamem_ref.config import load_config  # noqa: E402
from lamem_ref.tokenizer import PromptTokenizer  # noqa: E402
from lamem_train import data, decision, perception, relational  # noqa: E402
from lamem_train.build_model import build, sincos_at  # noqa: E402
from lamem_train.grad_vault import GradVault  # noqa: E402
from lamem_train.sampling import sample_chunk  # noqa: E402
from lamem_train.action_readout import ActionReadout  # noqa: E402
from lamem_train.unroll import Trainer  # noqa: E402
from lamem_train.variants import apply_variant  # noqa: E402

TOKENIZER = os.path.join(ROOT, "checkpoints/tiny-untrained/tokenizer.model")


def make_trainer(variant, window, n_episodes=1, aux_weight=0.0, state_weight=0.0, decisions=None,
                 decision_weight=1.0, decision_only=False, rehearse=0, prefix_weight=0.0, rehearse_all=False,
                 answer_weight=None, episodes=None, teacher=None, distill_weight=0.0):
    cfg, mode = apply_variant(load_config(os.path.join(ROOT, "configs/tiny.json")), variant)
    eps = episodes or data.load_episodes(f"synthetic:{n_episodes}", cfg.image_size)
    norm = data.Normalizer(data.statistics(eps, "s"))
    tok = PromptTokenizer(TOKENIZER, cfg.llm.max_instruction_tokens)
    model = build(cfg, mode, 0)
    abar = torch.tensor(alphas_cumprod(cfg.action_expert.train_steps), dtype=torch.float32)
    readout = ActionReadout(cfg) if aux_weight > 0 else None
    heads = (torch.nn.ModuleDict({k: perception.StateReadout(cfg.llm.hidden) for k in ("x_t", "z_action")})
             if state_weight > 0 else None)
    tr = Trainer(model, cfg, mode, eps, [tok.encode(e.instruction) for e in eps], [norm(e.chunks) for e in eps],
                 abar, window, 1, 2, 0.0, 0, readout, aux_weight, heads,
                 [perception.targets(e.states) for e in eps], state_weight,
                 decisions=decisions, decision_weight=decision_weight, decision_only=decision_only,
                 rehearse=rehearse, prefix_weight=prefix_weight, rehearse_all=rehearse_all,
                 answer_head=decision.AnswerHead(cfg.llm.hidden) if answer_weight is not None else None,
                 answer_weight=answer_weight or 0.0, teacher=teacher, distill_weight=distill_weight)
    return model, tr


def hidden_like(ep, goal_from=3):
    """A synthetic episode turned into a hidden-like one: three cups (kind 3)
    at pixels in three different patches, the waypoint on cup 1 from step
    goal_from on, so decision.candidates() names cup 1 of three there."""
    T = len(ep)
    objects = torch.tensor([[3, 0, 8, 8, 0.10, 0.0, 0.05, 1, 0],
                            [3, 0, 56, 8, -0.10, 0.0, 0.05, 1, 0],
                            [3, 0, 100, 100, 0.00, 0.1, 0.05, 1, 0]], dtype=torch.float32).repeat(T, 1, 1)
    states = ep.states.clone()
    states[:, 5:7] = torch.tensor([0.3, 0.3])  # at no cup
    states[goal_from:, 5:7] = torch.tensor([-0.10, 0.0])
    return dataclasses.replace(ep, task="hidden", objects=objects, states=states)


def grads(model, prefix):
    return {n: p.grad for n, p in model.named_parameters() if n.startswith(prefix)}


class GradientTest(unittest.TestCase):
    def test_curator_learns_through_the_window(self):
        model, tr = make_trainer("full", window=3)
        tr.iteration(0)
        g = grads(model, "curator.")
        self.assertEqual(len(g), 8)  # reduce, se_fc1, se_fc2, expand: weight + bias
        for n, v in g.items():
            self.assertIsNotNone(v, n)
            self.assertGreater(float(v.abs().sum()), 0.0, n)
        for prefix in ("seeker.", "condenser.short.", "condenser.long.", "weaver.b_s", "weaver.b_l"):
            self.assertTrue(any(v is not None and float(v.abs().sum()) > 0 for v in grads(model, prefix).values()),
                            prefix)

    def test_action_readout_adds_a_direct_gradient_and_is_not_part_of_the_model(self):
        # Zero-initialised head: the first step's loss equals the diffusion
        # loss plus aux_weight * |a_0|^2, and the head itself gets gradient.
        model0, tr0 = make_trainer("no_memory", window=2)
        model1, tr1 = make_trainer("no_memory", window=2, aux_weight=1.0)
        l0, _ = tr0.iteration(0)
        l1, _ = tr1.iteration(0)
        a0 = torch.stack([tr1.targets[0][t] for t in range(2)])
        self.assertAlmostEqual(l1 - l0, float((a0 ** 2).mean(dim=(1, 2)).mean()), places=5)
        self.assertGreater(float(tr1.readout.linear.weight.grad.abs().sum()), 0.0)
        self.assertFalse(any(n.startswith("readout") for n in model1.state_dict()))

    def test_perception_heads_reach_the_towers_and_are_not_part_of_the_model(self):
        # Same draws with and without the heads: the loss differs by exactly
        # state_weight * (head losses), and the vision towers get a gradient
        # from the state target alone when the diffusion loss is removed.
        model0, tr0 = make_trainer("no_memory", window=1)
        model1, tr1 = make_trainer("no_memory", window=1, state_weight=0.5)
        l0, _ = tr0.iteration(0)
        l1, _ = tr1.iteration(0)
        with torch.no_grad():
            trace = {}
            from lamem_train import policy_step
            ep, ids = tr1.episodes[0], tr1.prompts[0]
            z, _ = policy_step.step(model1, tr1.cfg, tr1.mode, None, None, 0, ep.images[0], ids, trace)
            tgt = tr1.state_targets[0][0]
            heads = tr1.perception_heads
            expect = 0.5 * (float(heads["x_t"].loss(trace["x_t"], tgt)) + float(heads["z_action"].loss(z, tgt)))
        self.assertAlmostEqual(l1 - l0, expect, places=4)
        self.assertGreater(float(heads["x_t"].mlp[2].weight.grad.abs().sum()), 0.0)
        self.assertFalse(any(n.startswith(("x_t", "z_action", "perception")) for n in model1.state_dict()))
        model1.zero_grad()
        heads["x_t"].loss(policy_step.encode_image(model1.vision, model1.projector, ep.images[0]), tgt).backward()
        self.assertGreater(float(model1.vision[0].patch_embed.proj.weight.grad.abs().sum()), 0.0)

    def test_state_targets_are_normalised_as_documented(self):
        st = torch.tensor([[0.15, -0.30, 0.075, 1.0, 0.0, 0.25, -0.30, 0.5, 0.0]])
        t = perception.targets(st)[0].tolist()
        for got, want in zip(t, [1.0, -2.0, 0.5, 1.0, -1.0, 1.0, 0.0, 2.0, -1.0]):  # offset z clipped to +2
            self.assertAlmostEqual(got, want, places=5)

    def test_patch_targets_put_each_object_in_its_patch(self):
        # 112 px, 8 x 8 patches of 14 px. Object 0: a kBowl (kind 1) of colour 2 at (20, 30) px -> patch
        # 2 * 8 + 1 = 17, offset (20/14 - 1, 30/14 - 2) * 2 - 1; object 1 is hidden at step 0, and at step 1
        # shares patch 17 (world order: it wins). Fingertip (100, 5) -> patch 7; waypoint (56, 111.9) -> 60.
        objs = torch.tensor([[[1, 2, 20, 30, 0, 0, 0.1, 1, 0], [0, -1, 25, 40, 0, 0, 0.1, 0, 0]],
                             [[1, 2, 20, 30, 0, 0, 0.1, 1, 0], [0, -1, 25, 40, 0, 0, 0.1, 1, 0]]], dtype=torch.float32)
        pix = torch.tensor([[100, 5, 56, 111.9]] * 2)
        tg = perception.patch_targets(objs, pix, 112, 8)
        self.assertEqual(tg["cls"].shape, (2, 64))
        self.assertEqual(tg["cls"][0, 17].item(), 1 + 1 * 9 + 3)
        self.assertEqual(int(tg["has"][0].sum()), 1)
        self.assertTrue(torch.allclose(tg["off"][0, 17], torch.tensor([2 * (20 / 14 - 1) - 1, 2 * (30 / 14 - 2) - 1])))
        self.assertEqual(tg["cls"][1, 17].item(), 1 + 0 * 9 + 0)
        self.assertEqual(tg["tip"].tolist(), [7, 7])
        self.assertEqual(tg["goal"].tolist(), [60, 60])
        self.assertTrue(torch.allclose(tg["tip_off"][0], torch.tensor([2 * (100 / 14 - 7) - 1, 2 * (5 / 14) - 1])))
        # With Step.state, the goal is the object nearest the waypoint horizontally (within 3 cm), not the one held.
        # Step 0: waypoint 13 cm above object 0 (x, y = 0, 0), gripper empty -> object 0's pixel (patch 17).
        # Step 1: holding object 1 (at the fingertip) over object 0, waypoint there -> still object 0, not the held one;
        # then a free-space waypoint (no object within 3 cm) -> the waypoint's own pixel (patch 60).
        states = torch.tensor([[0.2, 0.2, 0.2, 1, 0, 0.01, 0.0, 0.13, 1], [0.0, 0.0, 0.15, 0, 1, 0.005, 0.0, 0.13, 0],
                               [0.2, 0.2, 0.2, 1, 0, 0.2, -0.2, 0.13, 1]])
        objs3 = torch.cat([objs, objs[1:]])
        objs3[1, 1, 8] = 1  # object 1 is in the gripper, right over object 0 and nearer the waypoint
        objs3[1, 1, 4] = 0.004
        tg = perception.patch_targets(objs3, torch.cat([pix, pix[:1]]), 112, 8, states)
        self.assertEqual(tg["goal"].tolist(), [17, 17, 60])
        # The heads' shapes and a finite loss on random tokens.
        x = torch.randn(3, 64, 32)
        self.assertTrue(torch.isfinite(perception.PatchReadout(32).loss(x, tg)))
        self.assertEqual(perception.GoalPointer(32)(torch.randn(3, 8, 32), x).shape, (3, 64))

    def test_curator_gets_nothing_when_every_step_is_detached(self):
        model, tr = make_trainer("full", window=1)
        for it in range(3):
            tr.iteration(it)
            self.assertTrue(all(v is None or float(v.abs().sum()) == 0 for v in grads(model, "curator.").values()))
        self.assertGreater(len(tr.streams[0].short.units), 0)

    def test_merge_passes_half_the_gradient_to_each_unit(self):
        v = GradVault(2)
        leaves = [torch.tensor([[1.0, 0.0]], requires_grad=True), torch.tensor([[1.0, 0.1]], requires_grad=True),
                  torch.tensor([[-1.0, 0.0]], requires_grad=True)]
        for t, x in enumerate(leaves):
            v.append_mean_key(t, x)
        self.assertEqual(len(v.units), 2)  # units 0 and 1 (cosine ~1) merged
        v.units[0]["value"].sum().backward()
        self.assertTrue(torch.equal(leaves[0].grad, torch.full((1, 2), 0.5)))
        self.assertTrue(torch.equal(leaves[1].grad, torch.full((1, 2), 0.5)))
        self.assertIsNone(leaves[2].grad)
        v.detach_()
        self.assertFalse(v.units[0]["value"].requires_grad)


    def test_grad_vault_keeps_the_reference_bookkeeping(self):
        from lamem_ref.memory import Vault
        g = torch.Generator().manual_seed(3)
        ref, gv = Vault(4), GradVault(4)
        for t in range(20):
            x = torch.randn(2, 8, generator=g) + (t // 5)  # runs of similar units, so merges vary
            ref.append_mean_key(t, x)
            gv.append_mean_key(t, x.clone().requires_grad_())
        self.assertGreater(ref.merges, 10)
        self.assertEqual(len(ref.units), len(gv.units))
        for a, b in zip(ref.units, gv.units):
            ids = ("id", "first", "last", "count")
            self.assertEqual([a[k] for k in ids], [b[k] for k in ids])
            self.assertTrue(torch.equal(a["key"], b["key"]))
            self.assertTrue(torch.equal(a["value"], b["value"].detach()))

    def test_grad_vault_step_weights_rebuild_every_value(self):
        # memory_probe.py reads a unit's per-step weights "w" to tell how much of a retrieved value came from the
        # intro: they must sum to 1 and reproduce the merged value as the weighted sum of the written values.
        g = torch.Generator().manual_seed(5)
        gv, written = GradVault(4), {}
        for t in range(20):
            written[t] = torch.randn(2, 8, generator=g) + (t // 5)
            gv.append_mean_key(t, written[t])
        self.assertGreater(gv.merges, 10)
        self.assertTrue(any(len(u["w"]) > 2 for u in gv.units))
        for u in gv.units:
            self.assertEqual(sorted(u["w"]), list(range(u["first"], u["last"] + 1)))
            self.assertAlmostEqual(sum(u["w"].values()), 1.0, places=6)
            rebuilt = sum(w * written[s] for s, w in u["w"].items())
            self.assertTrue(torch.allclose(rebuilt, u["value"], atol=1e-5), u["id"])

    def test_sampler_matches_the_reference_ddim(self):
        model, _ = make_trainer("full", window=1)
        z = torch.randn(4, 256)
        for cfg_scale in (1.0, 1.5):
            a = sample_chunk(model.action_expert, z, None, 42, cfg_scale)
            self.assertTrue(torch.equal(a, ddim_sample(model.action_expert, z, 42, cfg_scale)))


def train(out, *extra):
    cmd = [sys.executable, os.path.join(TRAINING, "train.py"), "--data", "synthetic:2", "--window", "2",
           "--streams", "1", "--repeats", "2", "--out", out] + list(extra)
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if r.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} exited {r.returncode}:\n{r.stderr[-3000:]}")
    return r


class PretrainBatchTest(unittest.TestCase):
    def test_batched_vlm_readout_equals_the_weaver(self):
        # pretrain.py --target vlm vmaps the weaver over frames whose prompts have one length; each row must be
        # what the unbatched weaver (the exported model's eq. 9) gives for that frame.
        import pretrain
        from functorch import vmap
        from lamem_ref.vision import encode_image
        cfg = load_config(os.path.join(ROOT, "configs/tiny.json"))
        model = build(cfg, None, 3)
        torch.manual_seed(0)
        images = torch.randint(0, 256, (3, cfg.image_size, cfg.image_size, 3), dtype=torch.uint8)
        ids = torch.tensor([[1, 40, 41, 42, 43]] * 2 + [[1, 50, 51, 52, 53]])
        towers = lambda img: model.projector(torch.cat([v(img) for v in model.vision], -1))
        with torch.no_grad():
            z = vmap(lambda img, i: model.weaver(model.llm, i, towers(img)))(images, ids)
            for b in range(3):
                want = model.weaver(model.llm, ids[b].tolist(), encode_image(model.vision, model.projector, images[b]))
                self.assertLess(float((z[b] - want).abs().max()), 1e-4, b)
        class Ep:
            def __init__(self, instruction, n):
                self.instruction, self.n = instruction, n

            def __len__(self):
                return self.n

        class Tok:
            def encode(self, s):
                return [1] + [ord(w) for w in s.split()]
        groups = pretrain.prompt_groups([Ep("a b", 2), Ep("c d e", 3), Ep("f g", 1)], Tok())
        self.assertEqual(sorted(groups), [3, 4])
        self.assertEqual(groups[3][0].tolist(), [0, 1, 5])
        self.assertEqual(groups[4][0].tolist(), [2, 3, 4])
        self.assertEqual(groups[3][1].tolist(), [[1, 97, 98]] * 2 + [[1, 102, 103]])


class RelationalTest(unittest.TestCase):
    def test_targets_and_attention_term(self):
        # Patch centres are row-major like X_t; the goal-minus-fingertip target is the pixel difference / (S/2).
        c = relational.patch_centres(2)
        self.assertTrue(torch.equal(c, torch.tensor([[-.5, -.5], [.5, -.5], [-.5, .5], [.5, .5]])))
        objects = torch.zeros(1, 1, 9)
        objects[0, 0, 2:4] = torch.tensor([84.0, 28.0])                 # its pixel
        objects[0, 0, 4:6] = torch.tensor([0.10, 0.05])                 # its position, at the waypoint
        objects[0, 0, 7] = 1                                            # visible, not held
        pixels = torch.tensor([[28.0, 56.0, 0.0, 0.0]])                 # fingertip pixel
        states = torch.zeros(1, 9)
        states[0, 5:7] = torch.tensor([0.10, 0.06])                     # waypoint 1 cm from the object
        uv = relational.uv_targets(objects, pixels, states, 112)
        self.assertTrue(torch.allclose(uv, torch.tensor([[0.5, -0.5, -0.5, 0.0, 1.0, -0.5]])))
        # All attention on the goal patch for head 0 and on the fingertip's for head 1: the attention term is 0.
        head = relational.Relational(8, 2, 2)
        x, z = torch.zeros(1, 4, 8), torch.zeros(1, 2, 8)
        attn = torch.zeros(1, 4, 2, 6)
        attn[0, 0, :, 1 + 3] = 1
        attn[0, 1, :, 1 + 0] = 1
        goal, tip = torch.tensor([3]), torch.tensor([0])
        base = head.loss(x, z, attn, 1, uv, goal, tip)
        attn2 = attn.clone()
        attn2[0, 0, :, 1 + 3], attn2[0, 0, :, 1 + 2] = 0.5, 0.5        # half the goal head's mass elsewhere
        self.assertAlmostEqual(float(head.loss(x, z, attn2, 1, uv, goal, tip) - base), math.log(2), places=5)


class CliTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="lamem_train_smoke_")
        cls.straight = os.path.join(cls.tmp.name, "straight")
        train(cls.straight, "--steps", "2")

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_outputs(self):
        for f in ("loss.csv", "loss.png", "run.json", "state.pt", "checkpoint/config.json",
                  "checkpoint/model.safetensors", "checkpoint/tokenizer.model", "checkpoint/dataset_statistics.json"):
            self.assertTrue(os.path.exists(os.path.join(self.straight, f)), f)
        with open(os.path.join(self.straight, "run.json")) as f:
            run = json.load(f)
        self.assertEqual(run["iterations"], 2)
        self.assertLess(run["export"]["probe_max_abs_error"], 1e-2)  # F16 export stays close to fp32
        with open(os.path.join(self.straight, "loss.csv")) as f:
            self.assertEqual(len(f.read().strip().splitlines()), 3)  # header + 2 iterations

    def test_cpp_engine_runs_the_exported_checkpoint(self):
        self.run_sim(os.path.join(self.straight, "checkpoint"), "tiny-full")
        self.assertEqual(self.config(os.path.join(self.straight, "checkpoint"))["memory"]["consumer"], "weaver")

    def run_sim(self, ck, name):
        if not SIM or not os.path.exists(SIM):
            self.skipTest("no --sim lamem-sim binary given")
        r = subprocess.run([SIM, "--inprocess", "--checkpoint", ck, "--episodes", "1", "--steps", "3"],
                           capture_output=True, text=True, timeout=120)
        self.assertEqual(r.returncode, 0, r.stdout[-2000:] + r.stderr[-2000:])
        self.assertIn(name, r.stdout + r.stderr)
        self.assertIn("0 of 1 episodes incomplete", r.stdout + r.stderr)

    @staticmethod
    def config(ck):
        with open(os.path.join(ck, "config.json")) as f:
            return json.load(f)

    def test_resume_is_bit_identical(self):
        out = os.path.join(self.tmp.name, "resumed")
        train(out, "--steps", "1", "--schedule-steps", "2", "--no-export")
        with self.assertRaises(AssertionError):  # an existing run is never overwritten silently
            train(out, "--steps", "2", "--schedule-steps", "2", "--no-export")
        train(out, "--steps", "2", "--schedule-steps", "2", "--no-export", "--resume")
        a = torch.load(os.path.join(self.straight, "state.pt"))
        b = torch.load(os.path.join(out, "state.pt"))
        self.assertEqual(b["iteration"], 2)
        self.assertEqual([r[2] for r in a["rows"]], [r[2] for r in b["rows"]])
        for k, v in a["model"].items():
            self.assertTrue(torch.equal(v, b["model"][k]), k)

    def test_the_ema_is_what_is_exported_and_resumes(self):
        """--ema: the checkpoint holds the average (F16), not the live weights; a resumed run carries the average
        on bit-identically; an EMA a run was not started with is refused on resume."""
        a, b = os.path.join(self.tmp.name, "ema_a"), os.path.join(self.tmp.name, "ema_b")
        train(a, "--steps", "3", "--schedule-steps", "3", "--ema", "0.5")
        train(b, "--steps", "2", "--schedule-steps", "3", "--ema", "0.5", "--no-export")
        with self.assertRaises(AssertionError):
            train(b, "--steps", "3", "--schedule-steps", "3", "--ema", "0.9", "--resume")
        train(b, "--steps", "3", "--schedule-steps", "3", "--ema", "0.5", "--resume", "--no-export")
        sa, sb = torch.load(os.path.join(a, "state.pt")), torch.load(os.path.join(b, "state.pt"))
        self.assertTrue(sa["ema"] and set(sa["ema"]) <= set(sa["model"]), "the average of the trained weights")
        for k in sa["ema"]:
            self.assertTrue(torch.equal(sa["ema"][k], sb["ema"][k]), k)
        from lamem_ref.safetensors_io import load_file
        shipped = load_file(os.path.join(a, "checkpoint", "model.safetensors"))
        apart = [k for k in sa["ema"] if not torch.equal(sa["ema"][k], sa["model"][k])]
        self.assertTrue(apart, "three steps at decay 0.5 put the average apart from the live weights")
        for k in sa["ema"]:
            self.assertTrue(torch.equal(shipped[k], sa["ema"][k].half().float()), k)
        self.assertIn("the EMA (0.5) of the weights", self.config(os.path.join(a, "checkpoint"))["note"])

    def test_perception_pretraining_seeds_stage_two(self):
        # Stage 1 (pretrain.py) writes a resumable state with the towers,
        # projector and readout and a held-out report; stage 2 (train.py
        # --init, here with lr 0 so nothing moves) starts from exactly those
        # weights and that readout.
        pre = os.path.join(self.tmp.name, "perception")
        cmd = [sys.executable, os.path.join(LAB, "pretrain.py"), "--data", "synthetic:2", "--val", "synthetic:1",
               "--steps", "3", "--batch", "4", "--threads", "1", "--dense-weight", "1", "--out", pre]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        self.assertEqual(r.returncode, 0, r.stderr[-3000:])
        with open(os.path.join(pre, "run.json")) as f:
            run = json.load(f)
        self.assertEqual(run["iterations"], 3)
        self.assertIn("tip_err_cm", run["val"])
        self.assertLess(run["val"]["tip_err_cm"], 1e3)
        self.assertIn("tip_err_cm", run["val_constant_predictor"])
        self.assertLessEqual(run["val"]["patch_class_acc"], 1.0)  # the dense per-patch targets are reported
        self.assertIn("tip_patch_acc", run["val_constant_predictor"])
        self.assertNotEqual(subprocess.run(cmd, capture_output=True, text=True, timeout=300).returncode, 0,
                            "an existing stage-1 run is not overwritten without --resume")
        r = subprocess.run(cmd[:cmd.index("--steps") + 1] + ["4"] + cmd[cmd.index("--steps") + 2:] + ["--resume"],
                           capture_output=True, text=True, timeout=300)
        self.assertEqual(r.returncode, 0, r.stderr[-3000:])
        st1 = torch.load(os.path.join(pre, "state.pt"))
        self.assertEqual(st1["iteration"], 4)
        self.assertTrue(all(k.startswith(("vision.", "projector.")) for k in st1["model"]))
        self.assert_stage_two_takes_over(pre, "readout", "x_t")
        with self.assertRaises(AssertionError):  # not a stage-1 state
            train(os.path.join(self.tmp.name, "bad_init"), "--steps", "1", "--no-export",
                  "--init", os.path.join(self.straight, "loss.csv"))
        # Stage 1b (--target vlm) starts from stage 1, also trains LLM and weaver on Z_action's readout, and
        # stage 2 takes all of it over, both readouts seeding the two perception heads.
        vlm = os.path.join(self.tmp.name, "vlm")
        r = subprocess.run([sys.executable, os.path.join(LAB, "pretrain.py"), "--data", "synthetic:2",
                            "--val", "synthetic:1", "--target", "vlm", "--init", os.path.join(pre, "state.pt"),
                            "--steps", "2", "--batch", "3", "--threads", "1", "--dense-weight", "1", "--out", vlm],
                           capture_output=True, text=True, timeout=300)
        self.assertEqual(r.returncode, 0, r.stderr[-3000:])
        with open(os.path.join(vlm, "run.json")) as f:
            run = json.load(f)
        self.assertLess(run["val"]["z_action"]["to_waypoint_err_cm"], 1e3)
        self.assertIn("to_waypoint_err_cm", run["val_constant_predictor"]["z_action"])
        self.assertLessEqual(run["val"]["patches"]["goal_patch_acc"], 1.0)
        self.assertIn("goal_patch_acc", run["val_constant_predictor"]["patches"])
        st1b = torch.load(os.path.join(vlm, "state.pt"))
        self.assertTrue(any(k.startswith("llm.") for k in st1b["model"]))
        self.assertTrue(any(k.startswith("weaver.") for k in st1b["model"]))
        self.assertTrue(any(not torch.equal(v, st1b["model"][k]) for k, v in st1["model"].items()),
                        "stage 1b trains the towers and projector further")
        st2 = self.assert_stage_two_takes_over(vlm, "readout_z", "z_action", "--dense-weight", "1")
        for name in ("patches", "pointer"):  # the dense heads go on training in stage 2
            for k, v in st1b[name].items():
                self.assertTrue(torch.equal(v, st2["perception_heads"][name + "." + k]), k)
        # Stage 1c (--relational-weight, --diffusion-weight) starts from stage 1b, reports the relational and
        # diffusion probes, and stage 2 takes its action expert over as well.
        rel = os.path.join(self.tmp.name, "rel")
        r = subprocess.run([sys.executable, os.path.join(LAB, "pretrain.py"), "--data", "synthetic:2",
                            "--val", "synthetic:1", "--target", "vlm", "--init", os.path.join(vlm, "state.pt"),
                            "--steps", "2", "--batch", "3", "--threads", "1", "--dense-weight", "1",
                            "--relational-weight", "1", "--diffusion-weight", "1", "--out", rel],
                           capture_output=True, text=True, timeout=300)
        self.assertEqual(r.returncode, 0, r.stderr[-3000:])
        with open(os.path.join(rel, "run.json")) as f:
            run = json.load(f)
        for k in ("offset_err_px", "offset_zero_err_px", "goal_head_acc", "tip_head_acc"):
            self.assertTrue(math.isfinite(run["val"]["relational"][k]), k)
        d = run["val"]["diffusion"]
        self.assertTrue(0 < d["eps_mse_true"] < 10 and 0 < d["eps_mse_null"] < 10, d)
        st1c = torch.load(os.path.join(rel, "state.pt"))
        ae = [k for k in st1c["model"] if k.startswith("action_expert.")]
        self.assertTrue(ae)
        self.assertTrue(any(not torch.equal(st1c["model"][k], st1b["model"][k]) for k in st1b["model"]
                            if k.startswith("llm.")), "stage 1c trains the LLM")
        st2 = self.assert_stage_two_takes_over(rel, "readout_z", "z_action", "--dense-weight", "1",
                                               "--relational-weight", "1")
        for k, v in st1c["relational"].items():  # the relational heads go on training in stage 2
            self.assertTrue(torch.equal(v, st2["perception_heads"]["relational." + k]), k)
        # --train-only memory (the seventh recipe): two real optimizer steps move the memory path and nothing
        # that stage 1c trained, nor the heads that judge Z_action.
        mem_out = os.path.join(self.tmp.name, "memory_only")
        train(mem_out, "--steps", "2", "--warmup", "1", "--lr", "1e-3", "--init", os.path.join(rel, "state.pt"),
              "--train-only", "memory", "--state-weight", "1", "--dense-weight", "1", "--relational-weight", "1",
              "--no-export")
        st2m = torch.load(os.path.join(mem_out, "state.pt"))
        for k, v in st1c["model"].items():
            if not k.startswith(("curator.", "seeker.", "condenser.", "weaver.b_s", "weaver.b_l")):
                self.assertTrue(torch.equal(v, st2m["model"][k]), k)
        for k, v in st1c["relational"].items():
            self.assertTrue(torch.equal(v, st2m["perception_heads"]["relational." + k]), k)
        fresh = torch.load(os.path.join(self.tmp.name, "from_rel", "state.pt"))["model"]  # lr 0: the init values
        for prefix in ("curator.", "seeker.", "condenser.short.", "condenser.long."):
            self.assertTrue(any(not torch.equal(v, st2m["model"][k]) for k, v in fresh.items() if k.startswith(prefix)),
                            f"--train-only memory trains {prefix}")
        with self.assertRaises(AssertionError):
            train(os.path.join(self.tmp.name, "memory_no_init"), "--steps", "1", "--no-export",
                  "--train-only", "memory")
        # A stage-1c state is a whole memory-free model: export_run.py exports it as no_memory, and the C++
        # engine runs it; a state without the action expert is refused.
        r = subprocess.run([sys.executable, os.path.join(LAB, "export_run.py"), rel],
                           capture_output=True, text=True, timeout=300)
        self.assertEqual(r.returncode, 0, r.stdout[-2000:] + r.stderr[-2000:])
        ck = os.path.join(rel, "checkpoint")
        self.assertEqual(self.config(ck)["training_variant"], "no_memory")
        self.assertIn("stage 1c", self.config(ck)["note"])
        self.assertEqual(self.config(ck)["memory"]["consumer"], "weaver")
        r = subprocess.run([sys.executable, os.path.join(LAB, "export_run.py"), vlm],
                           capture_output=True, text=True, timeout=300)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("without the action expert", r.stderr)
        if SIM and os.path.exists(SIM):
            self.run_sim(ck, "tiny-no_memory")
        bad = subprocess.run([sys.executable, os.path.join(LAB, "pretrain.py"), "--data", "synthetic:2",
                              "--relational-weight", "1", "--steps", "1", "--out", os.path.join(self.tmp.name, "r2")],
                             capture_output=True, text=True, timeout=300)
        self.assertNotEqual(bad.returncode, 0)
        self.assertIn("--relational-weight needs --target vlm", bad.stderr)

    def assert_stage_two_takes_over(self, run, readout, head, *extra):
        """train.py --init <run>/state.pt with lr 0: the run's weights and its `readout` as perception head `head`."""
        out = os.path.join(self.tmp.name, "from_" + os.path.basename(run))
        train(out, "--steps", "1", "--init", os.path.join(run, "state.pt"), "--state-weight", "1", "--lr", "0",
              "--no-export", *extra)
        st1, st2 = torch.load(os.path.join(run, "state.pt")), torch.load(os.path.join(out, "state.pt"))
        for k, v in st1["model"].items():
            self.assertTrue(torch.equal(v, st2["model"][k]), k)
        for k, v in st1[readout].items():
            self.assertTrue(torch.equal(v, st2["perception_heads"][head + "." + k]), k)
        return st2

    def test_policy_side_export_runs_in_the_cpp_engine(self):
        out = os.path.join(self.tmp.name, "policy_side")
        train(out, "--steps", "1", "--variant", "policy_side", "--window", "3")
        ck = os.path.join(out, "checkpoint")
        self.assertEqual(self.config(ck)["memory"]["consumer"], "policy_side")
        self.assertFalse(os.path.exists(os.path.join(ck, "config.pytorch.json")))
        self.run_sim(ck, "tiny-policy_side")
        self.open_loop(ck, "policy_side")
        # An export of the old kind (config.pytorch.json, no config.json) is rewritten by export_run.py
        # from state.pt alone, with the same weights.
        with open(os.path.join(ck, "model.safetensors"), "rb") as f:
            weights = f.read()
        os.replace(os.path.join(ck, "config.json"), os.path.join(ck, "config.pytorch.json"))
        r = subprocess.run([sys.executable, os.path.join(LAB, "export_run.py"), out],
                           capture_output=True, text=True, timeout=120)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        self.assertEqual(self.config(ck)["memory"]["consumer"], "policy_side")
        self.assertFalse(os.path.exists(os.path.join(ck, "config.pytorch.json")))
        with open(os.path.join(ck, "model.safetensors"), "rb") as f:
            self.assertEqual(f.read(), weights)

    def test_raw_retrieval_export_runs_in_the_cpp_engine(self):
        out = os.path.join(self.tmp.name, "raw_retrieval")
        args = ("--steps", "1", "--variant", "raw_retrieval", "--window", "3")
        train(out, *args)
        ck = os.path.join(out, "checkpoint")
        cfg = self.config(ck)
        self.assertEqual(cfg["memory"]["consumer"], "raw_retrieval")
        from lamem_ref.safetensors_io import load_file
        keys = load_file(os.path.join(ck, "model.safetensors")).keys()
        self.assertFalse(any(k.startswith("condenser.") for k in keys))
        self.assertIn("policy_memory.pos", keys)
        self.run_sim(ck, "tiny-raw_retrieval")
        # --resume of a finished run trains nothing and re-exports with the current code.
        os.remove(os.path.join(ck, "config.json"))
        r = train(out, *args, "--resume")
        self.assertIn("exported", r.stderr)
        self.assertEqual(self.config(ck)["memory"]["consumer"], "raw_retrieval")

    def test_weaver_raw_export_runs_in_the_cpp_engine(self):
        # memory.consumer weaver_raw is the config's (a woven consumer), the variant stays "full": the retrieved
        # units themselves go into S_t, there is no condenser and no policy_memory.
        with open(os.path.join(ROOT, "configs/tiny.json")) as f:
            raw = json.load(f)
        raw["memory"]["consumer"] = "weaver_raw"
        cfg_path = os.path.join(self.tmp.name, "tiny_weaver_raw.json")
        with open(cfg_path, "w") as f:
            json.dump(raw, f)
        out = os.path.join(self.tmp.name, "weaver_raw")
        train(out, "--steps", "1", "--config", cfg_path, "--window", "3")
        ck = os.path.join(out, "checkpoint")
        self.assertEqual(self.config(ck)["memory"]["consumer"], "weaver_raw")
        from lamem_ref.safetensors_io import load_file
        keys = load_file(os.path.join(ck, "model.safetensors")).keys()
        self.assertFalse(any(k.startswith(("condenser.", "policy_memory.")) for k in keys))
        self.assertIn("curator.reduce.weight", keys)
        self.run_sim(ck, "tiny-full")
        self.open_loop(ck, "full")
        # The weaver's memory rows are the retrieved units: k N_s short and k N_a long rows at step k <= K.
        from lamem_train import policy_step
        from lamem_train.grad_vault import GradVault
        cfg, mode = apply_variant(load_config(cfg_path), "full")
        self.assertIsNone(mode)
        model = build(cfg, mode, 0)
        ep = data.load_episodes("synthetic:1", cfg.image_size)[0]
        tok = PromptTokenizer(TOKENIZER, cfg.llm.max_instruction_tokens)
        m = cfg.memory
        short, long_ = GradVault(m.capacity), GradVault(m.capacity)
        with torch.no_grad():
            for t in range(3):
                trace = {}
                policy_step.step(model, cfg, mode, short, long_, t, ep.images[t], tok.encode(ep.instruction), trace)
                rows = 0 if trace["memory"] is None else trace["memory"].shape[0]
                self.assertEqual(rows, min(t, m.top_k) * (m.n_short_tokens + cfg.llm.n_action_queries))
                self.assertEqual(trace["x_start"], 1 + rows)

    def test_open_loop_eval_of_the_cpp_export(self):
        self.open_loop(os.path.join(self.straight, "checkpoint"), "full")

    def test_conditioning_probe_reports_the_perception_heads(self):
        # The probe's state report aggregates the heads over every step: its
        # mse is the mean of the per-step head losses computed directly.
        import conditioning_probe
        from lamem_train import policy_step
        cfg, mode = apply_variant(load_config(os.path.join(ROOT, "configs/tiny.json")), "no_memory")
        model = build(cfg, mode, 0)
        ep = data.load_episodes("synthetic:1", cfg.image_size)[0]
        norm = data.Normalizer(data.statistics([ep], "s"))
        n = 3
        ep = data.Episode(ep.task, ep.instruction, ep.images[:n], ep.chunks[:n], ep.actions[:n], ep.in_intro[:n],
                          states=ep.states[:n], objects=ep.objects[:n], pixels=ep.pixels[:n])
        torch.manual_seed(5)
        heads = torch.nn.ModuleDict({k: perception.StateReadout(cfg.llm.hidden) for k in ("x_t", "z_action")})
        heads["patches"], heads["pointer"] = perception.PatchReadout(cfg.llm.hidden), perception.GoalPointer(cfg.llm.hidden)
        tok = PromptTokenizer(TOKENIZER, cfg.llm.max_instruction_tokens)
        r = conditioning_probe.probe(model, cfg, mode, [ep], norm, tok, 1, heads=heads)
        tgt = perception.targets(ep.states)
        with torch.no_grad():
            direct = []
            for t in range(n):
                trace = {}
                policy_step.step(model, cfg, mode, None, None, t, ep.images[t], tok.encode(ep.instruction), trace)
                direct.append(float(heads["x_t"].loss(trace["x_t"], tgt[t])))
        self.assertAlmostEqual(r["state_from_x_t"]["mse"], sum(direct) / n, places=5)
        self.assertIn("tip_err_cm", r["state_from_z_action"])
        self.assertTrue(0.0 <= r["patches"]["goal_patch_acc"] <= 1.0)

    def open_loop(self, ck, variant):
        import eval_open_loop
        model, cfg, mode, v, stats, tok_path = eval_open_loop.load_checkpoint(ck)
        self.assertEqual(v, variant)
        ep = data.load_episodes("synthetic:1", cfg.image_size)[0]
        n = 3  # a 3-step prefix keeps the test short (10 DDIM steps x CFG per step)
        ep = data.Episode(ep.task, ep.instruction, ep.images[:n], ep.chunks[:n], ep.actions[:n], ep.in_intro[:n])
        res = eval_open_loop.evaluate(model, cfg, mode, [ep], data.Normalizer(stats),
                                      PromptTokenizer(tok_path, cfg.llm.max_instruction_tokens))
        self.assertEqual(res["all"]["steps"], n)
        for k in ("chunk_mse", "first_mse", "gripper_agree"):
            self.assertTrue(0.0 <= res["all"][k] < 10.0, (k, res["all"][k]))
        a = res["all"]  # the plan-change split partitions the steps
        self.assertEqual(a["change_steps"], 1)  # round(0.1 * 2 candidate steps) -> at least one
        self.assertAlmostEqual(a["change_mse"] + a["steady_mse"] * (n - 1), a["chunk_mse"] * n, places=5)


class TrainOptionsTest(unittest.TestCase):
    def test_memory_pointer_adds_a_trained_head_and_its_loss(self):
        with tempfile.TemporaryDirectory() as d:
            base = ("--steps", "1", "--no-export", "--state-weight", "1", "--dense-weight", "1")
            train(os.path.join(d, "a"), *base)
            train(os.path.join(d, "b"), *base, "--memory-pointer-weight", "1")
            first = lambda run: float(open(os.path.join(d, run, "loss.csv")).read().splitlines()[1].split(",")[2])
            self.assertGreater(first("b"), first("a"))  # same draws; one more cross-entropy term (> 0)
            heads = torch.load(os.path.join(d, "b", "state.pt"))["perception_heads"]
            self.assertIn("memory_pointer.q.weight", heads)
            self.assertNotIn("memory_pointer.q.weight", torch.load(os.path.join(d, "a", "state.pt"))["perception_heads"])
            with self.assertRaisesRegex(AssertionError, "needs a variant with memory"):
                train(os.path.join(d, "c"), *base, "--memory-pointer-weight", "1", "--variant", "no_memory")
    def test_tasks_keeps_only_the_named_tasks_and_refuses_an_unknown_one(self):
        with tempfile.TemporaryDirectory() as d:
            r = train(os.path.join(d, "cue"), "--steps", "1", "--no-export", "--tasks", "synthetic_corner_cue")
            self.assertIn("2 episodes", r.stdout + r.stderr)
            self.assertEqual(torch.load(os.path.join(d, "cue", "state.pt"))["args"]["tasks"], "synthetic_corner_cue")
            with self.assertRaisesRegex(AssertionError, "--tasks pick_place: no such episode"):
                train(os.path.join(d, "none"), "--steps", "1", "--no-export", "--tasks", "pick_place")

    def test_a_train_state_seeds_a_second_stage_with_its_model_and_heads(self):
        with tempfile.TemporaryDirectory() as d:
            heads = ("--state-weight", "1", "--dense-weight", "1", "--memory-pointer-weight", "1")
            train(os.path.join(d, "a"), "--steps", "1", "--no-export", *heads)
            # lr 0: the second stage's one step changes nothing, so it must hold exactly what --init gave it
            train(os.path.join(d, "b"), "--steps", "1", "--no-export", "--lr", "0", "--init",
                  os.path.join(d, "a", "state.pt"), "--train-only", "memory", *heads)
            a, b = (torch.load(os.path.join(d, r, "state.pt")) for r in ("a", "b"))
            for part in ("model", "perception_heads"):
                self.assertEqual(a[part].keys(), b[part].keys())
                for k in a[part]:
                    self.assertTrue(torch.equal(a[part][k], b[part][k]), f"{part} {k}")

    def test_decision_only_refuses_data_without_a_memory_task(self):
        with tempfile.TemporaryDirectory() as d:
            with self.assertRaisesRegex(AssertionError, "--decision-only: no episode of synthetic:2 has a decision"):
                train(os.path.join(d, "a"), "--steps", "1", "--no-export", "--decision-only")
            with self.assertRaisesRegex(AssertionError, "--decision-tasks: pick_place has no decision step"):
                train(os.path.join(d, "b"), "--steps", "1", "--no-export", "--decision-only",
                      "--decision-tasks", "cue,pick_place")


class DecisionStepsTest(unittest.TestCase):
    def test_the_weight_scales_only_the_decision_steps(self):
        # One 4-step window, step 1 a decision step: the window loss is (l0 + w l1 + l2 + l3) / 4, so with the same
        # draws L(3) - L(1) = 2 (L(1) - L(0)) exactly (up to float rounding).
        loss = {w: make_trainer("full", window=4, decisions=[[1]], decision_weight=w)[1].iteration(0)[0]
                for w in (0.0, 1.0, 3.0)}
        self.assertGreater(loss[1.0] - loss[0.0], 0.0)
        self.assertAlmostEqual(loss[3.0] - loss[1.0], 2 * (loss[1.0] - loss[0.0]), places=5)

    def test_decision_only_trains_on_each_episode_prefix_alone(self):
        model, tr = make_trainer("full", window=1, n_episodes=2, decisions=[[3], [5, 6]], decision_only=True)
        seen = []
        for it in range(3):
            loss, steps = tr.iteration(it)
            s = tr.streams[0]
            seen.append(s.episode)
            self.assertEqual(steps, [4, 7][s.episode])  # the prefix up to the last decision step, whatever W
            self.assertEqual(s.t, steps)
            self.assertEqual(len(s.short.units), min(steps, tr.cfg.memory.capacity))  # every step wrote
        self.assertEqual(sorted(seen[:2]), [0, 1])  # a new episode every iteration
        # The loss at step 3 alone: a curator gradient means steps 0-2 were forwarded through the vault.
        self.assertTrue(any(v is not None and float(v.abs().sum()) > 0 for v in grads(model, "curator.").values()))

    def test_rehearsal_walks_the_other_episodes_in_windows_with_the_loss_at_every_step(self):
        model, tr = make_trainer("full", window=1, n_episodes=3, decisions=[[3], [], []], decision_only=True,
                                 rehearse=2)
        self.assertEqual(tr.pool, [0])
        self.assertEqual(tr.rehearsal_pool, [1, 2])
        r = tr.rehearsal
        loss, steps = tr.iteration(0)
        self.assertEqual(tr.streams[0].episode, 0)
        self.assertEqual(steps, 4 + 2)  # the decision prefix, then one 2-step rehearsal window
        first = r.episode
        self.assertIn(first, (1, 2))
        self.assertEqual((r.t, len(r.short.units)), (2, 2))
        tr.iteration(1)  # the rehearsal stream carries on in the same episode, its vaults too
        self.assertEqual((r.episode, r.t, len(r.short.units)), (first, 4, min(4, tr.cfg.memory.capacity)))
        # The rehearsal window adds its loss: the iteration's loss differs from the decision stream's alone.
        _, alone = make_trainer("full", window=1, n_episodes=3, decisions=[[3], [], []], decision_only=True)
        self.assertNotAlmostEqual(tr.iteration(2)[0], alone.iteration(2)[0], places=4)
        # A resumed trainer continues the rehearsal where the state left it.
        _, again = make_trainer("full", window=1, n_episodes=3, decisions=[[3], [], []], decision_only=True,
                                rehearse=2)
        again.load(tr.state())
        self.assertEqual((again.rehearsal.episode, again.rehearsal.t), (r.episode, r.t))
        with self.assertRaisesRegex(ValueError, "rehearse needs decision_only"):
            make_trainer("full", window=1, n_episodes=2, decisions=[[3], []], rehearse=2)
        with self.assertRaisesRegex(ValueError, "nothing to rehearse"):
            make_trainer("full", window=1, n_episodes=2, decisions=[[3], [4]], decision_only=True, rehearse=2)

    def test_rehearse_all_walks_the_decision_episodes_too(self):
        _, tr = make_trainer("full", window=1, n_episodes=3, decisions=[[3], [], [5]], decision_only=True,
                             rehearse=2, rehearse_all=True)
        self.assertEqual(tr.pool, [0, 2])  # the decision streams are unchanged
        self.assertEqual(tr.rehearsal_pool, [0, 1, 2])
        # with every episode a decision episode there is now something to rehearse
        _, every = make_trainer("full", window=1, n_episodes=2, decisions=[[3], [4]], decision_only=True,
                                rehearse=2, rehearse_all=True)
        self.assertEqual(every.rehearsal_pool, [0, 1])
        for it in range(3):  # 2-step windows walking a decision episode, past its decision prefix
            loss, steps = every.iteration(it)
            self.assertTrue(math.isfinite(loss))
            self.assertIn(every.rehearsal.episode, (0, 1))
            self.assertEqual(every.rehearsal.t, 2 * (it + 1))
        with self.assertRaisesRegex(ValueError, "rehearse_all needs rehearse"):
            make_trainer("full", window=1, n_episodes=2, decisions=[[3], []], decision_only=True, rehearse_all=True)

    def test_the_prefix_weight_adds_the_loss_at_the_steps_after_the_intro_before_the_decision(self):
        # The synthetic episodes' intro is steps 0-2. Decision step 6: the prefix is steps 0-6, and with weight
        # w > 0 the stream's loss is (w (l3 + l4 + l5) + l6) / 4 with the same draws at every w, so
        # L(1.5) - L(1) = L(1) - L(0.5).
        loss = {w: make_trainer("full", window=1, decisions=[[6]], decision_only=True,
                                prefix_weight=w)[1].iteration(0)[0] for w in (0.5, 1.0, 1.5)}
        self.assertGreater(loss[1.0] - loss[0.5], 0.0)
        self.assertAlmostEqual(loss[1.5] - loss[1.0], loss[1.0] - loss[0.5], places=5)
        # Off (0), the loss is step 6's alone: a different number, and the prefix's steps are still forwarded.
        _, off = make_trainer("full", window=1, decisions=[[6]], decision_only=True)
        alone, steps = off.iteration(0)
        self.assertEqual(steps, 7)
        self.assertNotAlmostEqual(alone, loss[1.0], places=4)
        # The intro's steps take no loss (the arm is frozen there): with decision step 3 every earlier step is in
        # the intro, and weight 1 gives exactly the loss without it.
        on = make_trainer("full", window=1, decisions=[[3]], decision_only=True, prefix_weight=1.0)[1].iteration(0)[0]
        self.assertEqual(on, make_trainer("full", window=1, decisions=[[3]], decision_only=True)[1].iteration(0)[0])
        with self.assertRaisesRegex(ValueError, "prefix_weight needs decision_only"):
            make_trainer("full", window=4, decisions=[[3]], prefix_weight=1.0)

    def test_the_answer_head_adds_the_candidate_cross_entropy_at_the_decision_steps(self):
        cfg = load_config(os.path.join(ROOT, "configs/tiny.json"))
        ep = hidden_like(data.load_episodes("synthetic:1", cfg.image_size)[0])
        self.assertEqual(decision.decision_steps(ep, 1), [3])
        cells, goal = decision.answer_cells(ep, 3, cfg.image_size, cfg.image_size // cfg.vision[0].patch)
        self.assertEqual(goal, 1)
        self.assertEqual(len(set(cells.tolist())), 3)  # three candidates in three patches
        # The same draws at every weight (the head's init is seeded the same): the loss is linear in the weight.
        loss = {}
        for w in (0.0, 1.0, 2.0):
            torch.manual_seed(5)
            model, tr = make_trainer("full", window=1, decisions=[[3]], decision_only=True, answer_weight=w,
                                     episodes=[ep])
            loss[w] = tr.iteration(0)[0]
            acc, acc_open, n = tr.answer_report()
            self.assertEqual(n, 1 if w else 0)  # one decision step, counted only when the head is on
            by_task = tr.answer_by_task()
            if w:
                self.assertIn(acc, (0.0, 1.0))
                self.assertEqual(by_task, {"hidden": (acc, 1)})
                self.assertIsNotNone(tr.answer_head.w.weight.grad)
                self.assertGreater(float(tr.answer_head.w.weight.grad.abs().sum()), 0.0)
            else:
                self.assertEqual(by_task, {})
        self.assertGreater(loss[1.0] - loss[0.0], 0.0)  # a cross-entropy over 3 candidates is > 0
        self.assertAlmostEqual(loss[2.0] - loss[1.0], loss[1.0] - loss[0.0], places=5)
        self.assertEqual(tr.answer_report()[2], 0)  # the report restarts its counts
        with self.assertRaisesRegex(ValueError, "answer_weight needs an answer_head"):
            Trainer(tr.model, tr.cfg, None, [ep], tr.prompts, tr.targets, tr.abar, 1, 1, 1, 0.0, 0,
                    decisions=[[3]], decision_only=True, answer_weight=1.0)
        with tempfile.TemporaryDirectory() as d:
            with self.assertRaisesRegex(AssertionError, "--answer-weight needs --decision-only"):
                train(os.path.join(d, "a"), "--steps", "1", "--no-export", "--answer-weight", "1")

    def test_distillation_pulls_z_action_toward_the_teacher_on_the_rehearsed_control_episodes(self):
        from lamem_train import distill
        z = torch.randn(4, 8)
        self.assertEqual(float(distill.loss(z, z)), 0.0)
        self.assertAlmostEqual(float(distill.loss(2 * z, z)), 1.0, places=6)  # |2z - z|^2 / |z|^2
        cfg = load_config(os.path.join(ROOT, "configs/tiny.json"))
        ep_hidden, ep_ctrl = data.load_episodes("synthetic:2", cfg.image_size)
        eps = [hidden_like(ep_hidden), ep_ctrl]
        decisions = [decision.decision_steps(e, 1) for e in eps]
        self.assertEqual(decisions, [[3], []])
        # The teacher: the student's own init, so the distance comes only from the memory tokens the student weaves
        # (the teacher weaves none). The same draws at every weight: the loss is linear in the weight.
        loss, student = {}, None
        for w in (0.0, 1.0, 2.0):
            teacher = distill.Teacher(make_trainer("full", window=1)[0])
            model, tr = make_trainer("full", window=5, decisions=decisions, decision_only=True, rehearse=3,
                                     episodes=eps, teacher=teacher if w else None, distill_weight=w)
            loss[w] = tr.iteration(0)[0]
            d, n = tr.distill_report()
            if w:
                self.assertEqual(n, 3)  # the rehearsal window of the control episode, every step
                self.assertGreater(d, 0.0)
                self.assertTrue(all(p.grad is None for p in teacher.model.parameters()))  # frozen, no graph
                self.assertGreater(float(sum(p.grad.abs().sum() for n_, p in model.named_parameters()
                                             if n_.startswith("llm.") and p.grad is not None)), 0.0)
            else:
                self.assertEqual(n, 0)
                self.assertTrue(math.isnan(d))
        self.assertGreater(loss[1.0] - loss[0.0], 0.0)
        self.assertAlmostEqual(loss[2.0] - loss[1.0], loss[1.0] - loss[0.0], places=5)
        with self.assertRaisesRegex(ValueError, "distill_weight needs a teacher and a rehearsal stream"):
            Trainer(tr.model, tr.cfg, None, eps, tr.prompts, tr.targets, tr.abar, 1, 1, 1, 0.0, 0,
                    decisions=decisions, decision_only=True, teacher=teacher, distill_weight=1.0)
        with tempfile.TemporaryDirectory() as d:
            with self.assertRaisesRegex(AssertionError, "--distill-weight > 0 and --distill-from go together"):
                train(os.path.join(d, "a"), "--steps", "1", "--no-export", "--distill-weight", "1")
            import train as train_py
            torch.save({"model": {}}, os.path.join(d, "empty.pt"))
            torch.save({"model": {"llm.embed_tokens.weight": torch.zeros(3, 3)}}, os.path.join(d, "other.pt"))
            for source, error in ((d, "cannot read"),  # a directory without model.safetensors
                                  (os.path.join(d, "empty.pt"), "no "),  # weights the student needs are missing
                                  (os.path.join(d, "other.pt"), "not a policy of this model")):
                args = argparse.Namespace(distill_from=source, seed=0)
                with self.assertRaisesRegex(ValueError, "--distill-from .*: " + error):
                    train_py.load_teacher(args, tr.cfg, None)

    def test_sequence_decides_at_each_change_of_button(self):
        # Three buttons; the waypoint on button 0, then 1, then 0 again, then 2 (a, b, a, c): the decision steps are
        # the first n after each change (the first goal is the instruction's, not a memory's).
        cfg = load_config(os.path.join(ROOT, "configs/tiny.json"))
        ep = hidden_like(data.load_episodes("synthetic:1", cfg.image_size)[0], goal_from=0)
        objects = ep.objects.clone()
        objects[:, :, 0] = 4  # buttons
        states = ep.states.clone()
        T = len(ep)
        self.assertGreaterEqual(T, 10)
        order = [0] * 3 + [1] * 3 + [0] * 2 + [2] * (T - 8)
        states[:, 5:7] = objects[0, order, 4:6]
        ep = dataclasses.replace(ep, task="sequence", objects=objects, states=states)
        self.assertEqual(decision.decision_steps(ep, 2), [3, 4, 6, 7, 8, 9])
        self.assertEqual(decision.decision_steps(ep, 1), [3, 6, 8])
        self.assertEqual(decision.answer_cells(ep, 8, cfg.image_size, cfg.image_size // cfg.vision[0].patch)[1], 2)

    def test_restore_decides_when_the_waypoint_returns_to_the_start_after_the_plate(self):
        # A block and a plate; the waypoint at the block (steps 0-2: not yet a decision, the block is still there),
        # at the plate (3-4), back at the start (5 on). The answer is the start's patch among all patches.
        cfg = load_config(os.path.join(ROOT, "configs/tiny.json"))
        grid = cfg.image_size // cfg.vision[0].patch
        T = 9
        objects = torch.tensor([[0, 0, 20, 30, -0.12, 0.12, 0.04, 1, 0],
                                [2, 0, 60, 35, 0.025, 0.168, 0.012, 1, 0]], dtype=torch.float32).repeat(T, 1, 1)
        objects[3:, 0, 8] = 1  # held from step 3 on
        objects[3:, 0, 2:4] = torch.tensor([50.0, 20.0])  # it has left its start
        states = torch.zeros(T, 9)
        states[:, 5:7] = objects[0, 0, 4:6]
        states[3:5, 5:7] = objects[0, 1, 4:6]

        class Ep:
            task, seed = "restore", 0

            def __len__(self):
                return T
        ep = Ep()
        ep.objects, ep.states = objects, states
        self.assertEqual(decision.decision_steps(ep, 3), [5, 6, 7])
        cells, goal = decision.answer_cells(ep, 5, cfg.image_size, grid)
        self.assertEqual(len(cells), grid * grid)
        cell = cfg.image_size / grid
        self.assertEqual(goal, int(30 // cell) * grid + int(20 // cell))  # the start's pixel, not where the block is
        ep.objects = objects.clone()
        ep.objects[:, 0, 8] = 0  # never carried: no decision
        self.assertEqual(decision.decision_steps(ep, 3), [])

    def test_decision_steps_are_the_first_look_alike_steps_after_the_intro(self):
        # hidden-like episode: two cups (kind 3) and a ball; intro = steps 0-1; the waypoint reaches cup 1 from
        # step 3 on.
        T = 7
        objects = torch.tensor([[3, 0, 10, 10, 0.10, 0.0, 0.05, 1, 0],
                                [3, 0, 50, 10, -0.10, 0.0, 0.05, 1, 0],
                                [2, 0, 30, 10, 0.00, 0.1, 0.02, 1, 0]], dtype=torch.float32).repeat(T, 1, 1)
        states = torch.zeros(T, 9)
        states[:, 5:7] = torch.tensor([0.0, 0.1])  # at the ball: not a candidate
        states[3:, 5:7] = torch.tensor([-0.10, 0.0])
        states[0, 5:7] = torch.tensor([-0.10, 0.0])  # a candidate goal during the intro does not count

        class Ep:
            task, seed = "hidden", 0
            in_intro = torch.tensor([True, True] + [False] * (T - 2))

            def __len__(self):
                return T
        ep = Ep()
        ep.objects, ep.states = objects, states
        self.assertEqual(decision.decision_steps(ep, 3), [3, 4, 5])
        self.assertEqual(decision.decision_steps(ep, 1), [3])
        ep.objects = objects.clone()
        ep.objects[4:, 0, 7] = 0  # one cup out of view from step 4: a single candidate is not a choice
        self.assertEqual(decision.decision_steps(ep, 3), [3])
        ep.task = "pick_place"
        self.assertEqual(decision.decision_steps(ep, 3), [])


class BuildInitTest(unittest.TestCase):
    def test_vit_tokens_say_where_they_are_at_init(self):
        """The sine-cosine pos_embed init: a linear read-out fitted on the
        tokens of 12 noise images finds each token's row and column in a 13th
        (R^2 about 0.92; the old N(0, 0.02) init gave below 0)."""
        from lamem_ref.vision import encode_image
        cfg, mode = apply_variant(load_config(os.path.join(ROOT, "configs/tiny.json")), "full")
        model = build(cfg, mode, 0)
        gen = torch.Generator().manual_seed(0)
        with torch.no_grad():
            xs = [encode_image(model.vision, model.projector,
                               torch.randint(0, 256, (cfg.image_size, cfg.image_size, 3), generator=gen,
                                             dtype=torch.uint8)) for _ in range(13)]
        grid = cfg.image_size // cfg.vision[0].patch
        idx = torch.arange(grid * grid)
        rc = torch.stack([idx // grid, idx % grid], -1).float()
        ones = torch.ones(grid * grid, 1)
        sol = torch.linalg.lstsq(torch.cat([torch.cat(xs[:12]), ones.repeat(12, 1)], 1), rc.repeat(12, 1)).solution
        pred = torch.cat([xs[12], ones], 1) @ sol
        r2 = 1 - ((pred - rc) ** 2).mean(0) / rc.var(0)
        self.assertGreater(float(r2.min()), 0.8, f"R^2 row/column {r2.tolist()}")
        for vit in model.vision:  # the table is still a parameter (training may move it)
            self.assertTrue(vit.pos_embed.requires_grad)


class ResidualCuratorTest(unittest.TestCase):
    def test_the_residual_curator_starts_as_the_pooled_evidence_and_trains(self):
        cfg = load_config(os.path.join(ROOT, "configs/tiny.json"))
        cfg.memory.n_short_tokens = 64  # as many as the patches: the pooling is the identity
        cfg.memory.curator_residual = True
        model = build(cfg, None, 0)
        x = torch.randn(64, cfg.llm.hidden, generator=torch.Generator().manual_seed(5))
        v = model.curator(x)
        self.assertTrue(torch.allclose(v, x, atol=1e-6))  # v_s = P + 0: X_t itself
        v.pow(2).sum().backward()
        self.assertGreater(float(model.curator.expand.weight.grad.abs().sum()), 0.0)
        cfg.memory.curator_residual = False
        self.assertFalse(torch.allclose(build(cfg, None, 0).curator(x), x, atol=1e-3))  # the plain SE bottleneck


class SlimStateTest(unittest.TestCase):
    def test_a_slim_state_starts_the_next_stage_from_the_rounded_weights(self):
        import slim_state
        cfg = load_config(os.path.join(ROOT, "configs/tiny.json"))
        model = build(cfg, None, 0)
        towers = {k: v for k, v in model.state_dict().items() if k.startswith(("vision.", "projector."))}
        head = perception.StateReadout(cfg.llm.hidden)
        opt = torch.optim.AdamW(head.parameters())
        head(torch.randn(4, cfg.llm.hidden)).sum().backward()
        opt.step()
        state = dict(model=towers, readout=head.state_dict(), readout_z=None, opt=opt.state_dict(), iteration=7,
                     args={"target": "state"}, rows=[1.0], reports=[])
        out = slim_state.slim(state)
        self.assertNotIn("opt", out)
        self.assertEqual((out["iteration"], out["args"], out["slim"]), (7, {"target": "state"}, "bfloat16"))
        self.assertTrue(all(v.dtype == torch.bfloat16 for v in out["model"].values()))
        self.assertTrue(all(v.dtype == torch.bfloat16 for v in out["readout"].values()))
        fresh = build(cfg, None, 1)  # --init: load_state_dict copies into float32 parameters
        fresh.load_state_dict(out["model"], strict=False)
        for k, v in towers.items():
            got = fresh.state_dict()[k]
            self.assertEqual(got.dtype, v.dtype)
            self.assertTrue(torch.equal(got, v.to(torch.bfloat16).float()), k)
            self.assertLessEqual(float((got - v).abs().max()), float(v.abs().max()) * 2 ** -8 + 1e-30, k)
        with self.assertRaises(ValueError):
            slim_state.slim({"opt": {}})


class TimeCodeTest(unittest.TestCase):
    def test_the_code_reaches_the_condenser_and_leaves_the_vault_alone(self):
        from lamem_ref import memory as mem
        c = 256
        self.assertTrue(torch.equal(mem.time_code(3, 7, c, 0.5), mem.time_code(5, 5, c, 0.5)))  # the midpoint
        self.assertAlmostEqual(float(mem.time_code(0, 40, c, 0.5).norm()), 0.5 * math.sqrt(c / 2), places=4)
        self.assertGreater(float((mem.time_code(0, 0, c, 1.0) - mem.time_code(1, 1, c, 1.0)).norm()), 1.0)
        cfg = load_config(os.path.join(ROOT, "configs/tiny.json"))
        self.assertEqual(build(cfg, None, 0).seeker.cfg.time_code, 0.0)  # absent: off
        cfg.memory.time_code = 0.5
        model = build(cfg, None, 0)
        self.assertEqual(model.seeker.cfg.time_code, 0.5)
        gen = torch.Generator().manual_seed(3)
        vault = GradVault(4)
        for t in range(6):  # merges happen: a unit covers several steps
            vault.append_mean_key(t, torch.randn(4, c, generator=gen))
        units = vault.units
        stored = [u["value"].clone() for u in units]
        empty = torch.zeros(0, c)
        z = mem.evidence(units, model.seeker.cfg, empty)
        self.assertTrue(all(torch.equal(u["value"], v) for u, v in zip(units, stored)))  # the vault keeps its values
        want = torch.cat([u["value"] + mem.time_code(u["first"], u["last"], c, 0.5) for u in units])
        self.assertTrue(torch.equal(z, want))
        off = dataclasses.replace(model.seeker.cfg, time_code=0.0)
        self.assertTrue(torch.equal(mem.evidence(units, off, empty), torch.cat([u["value"] for u in units])))
        self.assertEqual(mem.evidence([], off, empty).shape, (0, c))
        self.assertFalse(torch.equal(z, mem.evidence(units, off, empty)))


class MemoryDrillTest(unittest.TestCase):
    def test_the_decision_loss_trains_the_whole_short_term_path(self):
        import memory_drill
        from lamem_ref import memory as mem
        cfg, mode = apply_variant(load_config(os.path.join(ROOT, "configs/tiny.json")), "full")
        model = build(cfg, mode, 0)
        gen = torch.Generator().manual_seed(1)
        p = (cfg.image_size // cfg.vision[0].patch) ** 2
        ep = ([torch.randn(p, cfg.llm.hidden, generator=gen) for _ in range(6)],
              torch.randn(3, cfg.llm.hidden, generator=gen),
              [(4, torch.tensor([1, 20, 40]), 2), (5, torch.tensor([1, 20, 40]), 2)])
        for tokens in (4, 0):
            drill = memory_drill.Drill(model, cfg, tokens)
            for q in drill.params:
                q.grad = None
            loss, hits, lit, _ = drill.episode(ep)
            self.assertEqual(len(hits), 2)
            self.assertEqual(lit[0], 1.0)  # step 4 retrieves units 0-3: the lit steps
            self.assertTrue(math.isfinite(float(loss)) and float(loss) > 0)
            loss.backward()
            parts = [drill.seeker, drill.former, drill.pointer] + ([drill.curator] if tokens else [])
            for part in parts:  # the curator only through the vault values written at steps 0-3
                self.assertTrue(any(q.grad is not None and float(q.grad.abs().sum()) > 0 for q in part.parameters()))
            self.assertEqual(drill.curator is None, tokens == 0)
        for former in ("fresh", "none"):  # the patch -> memory read-out, with a new F_v or none
            drill = memory_drill.Drill(model, cfg, 16, readout="lookup", former=former)
            loss, hits, _, _ = drill.episode(ep)
            loss.backward()
            self.assertIsInstance(drill.pointer, memory_drill.Lookup)
            self.assertEqual(drill.use_former, former != "none")
            for part in [drill.pointer, drill.curator] + ([drill.former] if former == "fresh" else []):
                self.assertTrue(any(q.grad is not None and float(q.grad.abs().sum()) > 0 for q in part.parameters()))
            if former == "fresh":
                self.assertIsNot(drill.former, model.condenser.short)
        wide = memory_drill.Drill(model, cfg, 16, readout="lookup", former="fresh", slots=64)
        self.assertEqual(tuple(wide.former.slots.shape), (64, cfg.llm.hidden))
        self.assertEqual(tuple(wide.former(torch.zeros(4, cfg.llm.hidden), ep[0][0]).shape), (64, cfg.llm.hidden))
        before = [x.clone() for x in ep[0]]
        memory_drill.add_position([ep], 1.0)  # the same code on every step, one row per patch, as long as a token
        added = [x - b for x, b in zip(ep[0], before)]
        self.assertTrue(all(torch.allclose(a, added[0], atol=1e-5) for a in added))
        self.assertAlmostEqual(float(added[0].norm(dim=-1).mean()), float(before[0].norm(dim=-1).mean()), places=3)
        self.assertEqual(len({tuple(r.round(decimals=4).tolist()) for r in added[0]}), p)
        timed = memory_drill.Drill(model, cfg, 4, time_code=1.0, token_norm=2.0)
        merged, single = timed.when(dict(w={0: 0.5, 2: 0.5})), timed.when(dict(w={1: 1.0}))
        self.assertTrue(torch.allclose(merged, single))  # a code of the unit's mean step, as long as a token
        self.assertAlmostEqual(float(single.norm()), 2.0, places=4)
        self.assertGreater(float((timed.when(dict(w={0: 1.0})) - single).norm()), 0.1)
        self.assertEqual(memory_drill.Drill(model, cfg, 4).when(dict(w={1: 1.0})), 0.0)
        mid = memory_drill.Drill(model, cfg, 4, time_code=1.0, token_norm=2.0, time_kind="midpoint")
        skewed = dict(first=0, last=4, w={0: 0.75, 4: 0.25})  # weighted mean 1, midpoint 2
        self.assertTrue(torch.allclose(mid.when(skewed), mid.when(dict(first=2, last=2, w={2: 1.0}))))
        self.assertTrue(torch.allclose(timed.when(skewed), single))
        self.assertTrue(torch.allclose(mid.when(skewed) / 2.0, mem.time_code(0, 4, cfg.llm.hidden, 1.0)
                                       / mem.time_code(0, 4, cfg.llm.hidden, 1.0).norm(), atol=1e-6))
        n, c = 16, cfg.llm.hidden  # --slot-init grid: slot i is the code of region i, as long as a token
        grid = memory_drill.Drill(model, cfg, 0, former="fresh", slots=n, slot_init="grid", token_norm=3.0, anchor=2.0)
        self.assertTrue(torch.allclose(grid.former.slots.norm(dim=-1), torch.full((n,), 3.0)))
        centre = sincos_at(torch.tensor([0.5]), torch.tensor([4.5]), c)  # region (0, 2) of a 4 x 4 tiling of 8 x 8
        self.assertGreater(float(torch.nn.functional.cosine_similarity(grid.former.slots[2], centre[0], 0)), 0.9999)
        qkv = grid.former.blocks[0].attn.qkv  # --anchor: q and k maps start as 2 I, v untouched
        self.assertTrue(torch.equal(qkv.weight[:c], 2 * torch.eye(c)) and torch.equal(qkv.weight[c:2 * c], 2 * torch.eye(c)))
        self.assertFalse(torch.equal(qkv.weight[2 * c:], torch.zeros(c, c)))
        zeroed = memory_drill.Drill(model, cfg, 0, readout="lookup", former="fresh", zero=("readout", "proj"))
        self.assertEqual(float(zeroed.pointer.w.weight.abs().sum() + zeroed.former.proj.weight.abs().sum()), 0.0)
        pool = memory_drill.Drill(model, cfg, 0, former="fresh", slots=n, slot_init="pool")
        self.assertEqual(float(pool.former.slots.abs().sum()), 0.0)
        units = torch.stack([torch.randn(p, c, generator=gen) for _ in range(2)])
        with torch.no_grad():  # with every block's attention and MLP silenced, F_v's slots are the units' pooled regions
            for blk in pool.former.blocks:
                for lin in (blk.attn.proj, blk.mlp.fc2):
                    lin.weight.zero_()
                    lin.bias.zero_()
            got = pool.pooled_former(torch.zeros(4, c), units.reshape(2 * p, c), 2)
            g = math.isqrt(p)
            region = units.reshape(2, g, g, c)[:, :g // 4, g // 4:g // 2].mean((0, 1, 2))  # region (0, 1) of 4 x 4
            ref = pool.former.proj(pool.former.norm(region))
        self.assertTrue(torch.allclose(got[1], ref, atol=1e-5))
        pooled = memory_drill.Drill(model, cfg, 16, curator="pool")  # --curator pool | residual
        resid = memory_drill.Drill(model, cfg, 16, curator="residual")
        x0 = ep[0][0]
        g = math.isqrt(p)
        want = x0.reshape(g, g, c)[:g // 4, g // 4:g // 2].mean((0, 1))  # region (0, 1) of 4 x 4
        self.assertTrue(torch.allclose(pooled.curator(x0)[1], want, atol=1e-5))
        self.assertEqual(list(pooled.curator.parameters()), [])
        self.assertTrue(torch.allclose(resid.curator(x0), pooled.curator(x0), atol=1e-6))  # the SE path starts at 0
        resid.curator(x0).pow(2).sum().backward()
        self.assertGreater(float(resid.curator.expand.weight.grad.abs().sum()), 0.0)
        woven = memory_drill.Drill(model, cfg, 0, readout="weaver", former="none")  # the LLM over eq. 9's sequence
        loss, hits, _, _ = woven.episode(ep)
        loss.backward()
        self.assertIs(woven.pointer.llm, model.llm)
        for part in (woven.pointer.w, model.llm.layers[0], woven.seeker):
            self.assertTrue(any(q.grad is not None and float(q.grad.abs().sum()) > 0 for q in part.parameters()))
        with torch.no_grad():
            m, x = ep[0][0][:8], ep[0][1]
            self.assertEqual(tuple(woven.pointer(m, x, ep[1]).shape), (p,))
            seq = torch.cat([ep[1][:1], m + model.weaver.b_s, x, ep[1][1:], model.weaver.action_queries])
            h = model.llm(seq)
            self.assertTrue(torch.allclose(woven.pointer(m, x, ep[1]), woven.pointer.w(h[9:9 + p])[:, 0], atol=1e-5))
        spread = memory_drill.Drill(model, cfg, 0, readout="lookup", former="none")  # raw tokens: they differ
        self.assertGreater(sum(spread.episode(ep)[3]) / 2, 0.1)
        every = memory_drill.Drill(model, cfg, 4, top_k=cfg.memory.capacity)
        self.assertEqual(every.episode(ep)[2], [1.0, 0.8])  # step 5 reads all five units, one of them unlit
        oracle = memory_drill.Drill(model, cfg, 4, oracle=True)
        self.assertEqual(oracle.episode(ep)[2], [1.0, 1.0])  # the lit frame alone, whatever the vault holds


class MemoryProbeTest(unittest.TestCase):
    def test_intro_share_of_retrieved_units(self):
        import memory_probe
        units = [dict(first=0, last=3, w={0: 0.125, 1: 0.125, 2: 0.25, 3: 0.5}), dict(first=7, last=7, w={7: 1.0})]
        hit, mass = memory_probe.intro_stats(units, [0, 1, 2])
        self.assertEqual(hit, 1.0)
        self.assertAlmostEqual(mass, (0.5 + 0.0) / 2)
        self.assertEqual(memory_probe.intro_stats(units[1:], [0, 1, 2]), (0.0, 0.0))
        self.assertEqual(memory_probe.intro_stats([], [0]), (0.0, 0.0))

    def test_decision_sums_are_averaged_over_the_decision_steps(self):
        import memory_probe
        acc = dict(episodes=2, steps=20, decision_steps=4, decision=2.0, decision_chance=4 / 3, memory_decision=3.0,
                   candidate=10.0, mem_attention=1.0)
        memory_probe.averages(acc)
        self.assertEqual((acc["decision"], acc["memory_decision"], acc["candidate"]), (0.5, 0.75, 0.5))
        self.assertAlmostEqual(acc["decision_chance"], 1 / 3)
        self.assertEqual((acc["episodes"], acc["steps"], acc["decision_steps"], acc["mem_attention"]), (2, 20, 4, 0.05))

    def test_goal_object_follows_the_waypoint_and_skips_held_or_hidden(self):
        # Step.objects rows: kind, colour, u, v, x, y, top z, visible, held; Step.state[5:7] is the waypoint's x, y.
        objects = torch.tensor([[1, 0, 0, 0, 0.10, 0.00, 0.02, 1, 0],
                                [1, 0, 0, 0, -0.10, 0.00, 0.02, 1, 0],
                                [0, 0, 0, 0, -0.11, 0.01, 0.04, 1, 1]])
        state = torch.zeros(9)
        state[5:7] = torch.tensor([-0.105, 0.0])
        self.assertEqual(decision.goal_object(objects, state), 1)  # the held block is nearer but skipped
        objects[1, 7] = 0  # hidden
        self.assertIsNone(decision.goal_object(objects, state))
        state[5:7] = torch.tensor([0.11, 0.0])
        self.assertEqual(decision.goal_object(objects, state), 0)

    def test_pointer_head_loads_from_either_training_state(self):
        import memory_probe
        p = perception.GoalPointer(32)
        with tempfile.TemporaryDirectory() as d:
            a, b, c = (os.path.join(d, n) for n in ("pre.pt", "train.pt", "none.pt"))
            torch.save(dict(pointer=p.state_dict()), a)
            heads = torch.nn.ModuleDict({"pointer": p})
            torch.save(dict(perception_heads=heads.state_dict()), b)
            torch.save(dict(perception_heads=None), c)
            for path in (a, b):
                q = memory_probe.load_pointer(path, 32)
                self.assertTrue(torch.equal(q.q.weight, p.q.weight))
            with self.assertRaisesRegex(ValueError, "no goal pointer"):
                memory_probe.load_pointer(c, 32)


class AnswerProbeTest(unittest.TestCase):
    def test_linear_probe_reads_a_linear_answer_and_not_noise(self):
        import answer_probe
        g = torch.Generator().manual_seed(7)
        y = torch.randint(0, 3, (150,), generator=g)
        x = torch.randn(150, 40, generator=g)
        x_coded = x.clone()
        x_coded[:, :3] += 4.0 * torch.nn.functional.one_hot(y, 3)  # the answer, linearly readable
        self.assertGreater(answer_probe.fit_score(x_coded, y, 3, 100), 0.85)
        self.assertLess(answer_probe.fit_score(x, y, 3, 100), 0.6)  # labels independent of x: about 1/3
        self.assertTrue(math.isnan(answer_probe.fit_score(torch.zeros(150, 4), y, 3, 100)))  # a stage that is absent


class PlanChangeTest(unittest.TestCase):
    def test_flags_the_step_where_the_shifted_chunk_stops_predicting(self):
        import eval_open_loop
        # A constant-velocity plan: chunk t is chunk t-1 shifted by one step, except that the plan turns at t = 7.
        T, H = 20, 16
        pos = lambda t, h: float(t + h) if t < 7 else float(-(t + h))
        target = torch.tensor([[[pos(t, h)] * 7 for h in range(H)] for t in range(T)])
        flags = eval_open_loop.plan_changes(target, fraction=0.05)
        self.assertEqual(flags.nonzero().flatten().tolist(), [7])
        self.assertFalse(bool(eval_open_loop.plan_changes(target[:1])[0]))


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--sim", default="")
    args, rest = ap.parse_known_args()
    SIM = args.sim
    torch.set_num_threads(1)
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
