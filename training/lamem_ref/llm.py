"""LLaMA-2-style decoder over input embeddings (RMSNorm, RoPE, SwiGLU,
causal attention, no biases), HF state-dict names. Mirrors
services/reasoner/llama.h.

Gated memory (memory.gate "tanh", docs/MODEL.md "Memory gate"): the memory
tokens M [P x C] run through the same layers beside the sequence S [T x C]
(positions 0..P-1 and 0..T-1), attending causally among themselves; every
token of S attends S causally, exactly as without memory, plus
tanh(g_{l,h}) times its attention over M (head h, layer l; a Flamingo-style
gate, self_attn.memory_gate [heads], initialised at 0). At g = 0 the
sequence's hidden states are those of the model without memory, bit for bit
(the sequence's projections are computed apart from the memory's),
so a memory stage starts at the per-frame policy and can only add."""

import math

import torch
import torch.nn as nn
import torch.nn.functional as F

from .nn import RMSNorm, apply_rope, rope_cos_sin


def _attend(q, k, v, causal):
    s = (q @ k.transpose(1, 2)) * (1.0 / math.sqrt(q.shape[-1]))
    if causal:
        s = s.masked_fill(~torch.ones(q.shape[1], k.shape[1], dtype=torch.bool).tril(), float("-inf"))
    p = torch.softmax(s, -1)
    return p @ v, p


class SelfAttn(nn.Module):
    def __init__(self, c, heads, gated=False):
        super().__init__()
        self.heads = heads
        if gated:
            self.memory_gate = nn.Parameter(torch.zeros(heads))
        self.q_proj = nn.Linear(c, c, bias=False)
        self.k_proj = nn.Linear(c, c, bias=False)
        self.v_proj = nn.Linear(c, c, bias=False)
        self.o_proj = nn.Linear(c, c, bias=False)

    def _qkv(self, x, cos, sin):
        t, c = x.shape
        d = c // self.heads
        q, k, v = (p(x).reshape(t, self.heads, d).transpose(0, 1) for p in (self.q_proj, self.k_proj, self.v_proj))
        return apply_rope(q, cos, sin), apply_rope(k, cos, sin), v

    def forward(self, x, cos, sin, probs=None, m=None, mcos=None, msin=None, gate=None):
        """x: the sequence [T, C]; m: the gated memory tokens [P, C] or None;
        gate: a value that replaces tanh(memory_gate) (training-only: train.py --open-gate-weight).
        probs: a list to append the sequence's attention probabilities [heads, T, T] to (training-only).
        Returns the sequence's output (and the memory's, with m)."""
        t, c = x.shape
        q, k, v = self._qkv(x, cos, sin)
        a, p = _attend(q, k, v, True)
        if probs is not None:
            probs.append(p)
        if m is None:
            return self.o_proj(a.transpose(0, 1).reshape(t, c))
        qm, km, vm = self._qkv(m, mcos, msin)
        cross, _ = _attend(q, km, vm, False)
        g = torch.tanh(self.memory_gate) if gate is None else torch.full_like(self.memory_gate, gate)
        a = a + g[:, None, None] * cross
        am, _ = _attend(qm, km, vm, True)
        return (self.o_proj(a.transpose(0, 1).reshape(t, c)),
                self.o_proj(am.transpose(0, 1).reshape(m.shape[0], c)))


class SwiGLU(nn.Module):
    def __init__(self, c, ffn):
        super().__init__()
        self.gate_proj = nn.Linear(c, ffn, bias=False)
        self.up_proj = nn.Linear(c, ffn, bias=False)
        self.down_proj = nn.Linear(ffn, c, bias=False)

    def forward(self, x):
        return self.down_proj(F.silu(self.gate_proj(x)) * self.up_proj(x))


class Layer(nn.Module):
    def __init__(self, lc, gated=False):
        super().__init__()
        self.input_layernorm = RMSNorm(lc.hidden, lc.rms_eps)
        self.self_attn = SelfAttn(lc.hidden, lc.heads, gated)
        self.post_attention_layernorm = RMSNorm(lc.hidden, lc.rms_eps)
        self.mlp = SwiGLU(lc.hidden, lc.ffn)

    def forward(self, x, cos, sin, probs=None, m=None, mcos=None, msin=None, gate=None):
        if m is None:
            x = x + self.self_attn(self.input_layernorm(x), cos, sin, probs)
            return x + self.mlp(self.post_attention_layernorm(x))
        ax, am = self.self_attn(self.input_layernorm(x), cos, sin, probs, self.input_layernorm(m), mcos, msin, gate)
        x, m = x + ax, m + am
        return x + self.mlp(self.post_attention_layernorm(x)), m + self.mlp(self.post_attention_layernorm(m))


class Llama(nn.Module):
    def __init__(self, lc, gated=False):
        super().__init__()
        self.lc = lc
        self.gated = gated
        self.embed_tokens = nn.Embedding(lc.vocab, lc.hidden)
        self.layers = nn.ModuleList([Layer(lc, gated) for _ in range(lc.layers)])
        self.norm = RMSNorm(lc.hidden, lc.rms_eps)

    def forward(self, x, probs=None, memory=None, gate=None):
        """x: input embeddings [T, C] -> final-norm hidden states [T, C].
        probs: a list that receives the last layer's attention probabilities
        [heads, T, T] (training-only: lamem_train/relational.py).
        memory: the gated memory tokens [P, C] (a gated model only; None or
        P = 0: none). gate: see SelfAttn.forward."""
        n_mem = 0 if memory is None else memory.shape[0]
        if n_mem and not self.gated:
            raise ValueError("llm: memory tokens given to a decoder without memory gates")
        d = self.lc.hidden // self.lc.heads
        cos, sin = rope_cos_sin(d, self.lc.rope_theta, torch.arange(x.shape[0]))
        mcos, msin = rope_cos_sin(d, self.lc.rope_theta, torch.arange(n_mem)) if n_mem else (None, None)
        last = len(self.layers) - 1
        for i, layer in enumerate(self.layers):
            if n_mem:
                x, memory = layer(x, cos, sin, probs if i == last else None, memory, mcos, msin, gate)
            else:
                x = layer(x, cos, sin, probs if i == last else None)
        return self.norm(x)
