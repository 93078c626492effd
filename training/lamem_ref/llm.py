"""LLaMA-2-style decoder over input embeddings (RMSNorm, RoPE, SwiGLU,
causal attention, no biases), HF state-dict names. Mirrors
services/reasoner/llama.h."""

import math

import torch
import torch.nn as nn
import torch.nn.functional as F

from .nn import RMSNorm, apply_rope, rope_cos_sin


class SelfAttn(nn.Module):
    def __init__(self, c, heads):
        super().__init__()
        self.heads = heads
        self.q_proj = nn.Linear(c, c, bias=False)
        self.k_proj = nn.Linear(c, c, bias=False)
        self.v_proj = nn.Linear(c, c, bias=False)
        self.o_proj = nn.Linear(c, c, bias=False)

    def forward(self, x, cos, sin, probs=None):
        """probs: a list to append the attention probabilities [heads, T, T] to (training-only)."""
        t, c = x.shape
        d = c // self.heads
        q = self.q_proj(x).reshape(t, self.heads, d).transpose(0, 1)
        k = self.k_proj(x).reshape(t, self.heads, d).transpose(0, 1)
        v = self.v_proj(x).reshape(t, self.heads, d).transpose(0, 1)
        q, k = apply_rope(q, cos, sin), apply_rope(k, cos, sin)
        s = (q @ k.transpose(1, 2)) * (1.0 / math.sqrt(d))
        causal = torch.ones(t, t, dtype=torch.bool).tril()
        s = s.masked_fill(~causal, float("-inf"))
        p = torch.softmax(s, -1)
        if probs is not None:
            probs.append(p)
        a = p @ v
        return self.o_proj(a.transpose(0, 1).reshape(t, c))


class SwiGLU(nn.Module):
    def __init__(self, c, ffn):
        super().__init__()
        self.gate_proj = nn.Linear(c, ffn, bias=False)
        self.up_proj = nn.Linear(c, ffn, bias=False)
        self.down_proj = nn.Linear(ffn, c, bias=False)

    def forward(self, x):
        return self.down_proj(F.silu(self.gate_proj(x)) * self.up_proj(x))


class Layer(nn.Module):
    def __init__(self, lc):
        super().__init__()
        self.input_layernorm = RMSNorm(lc.hidden, lc.rms_eps)
        self.self_attn = SelfAttn(lc.hidden, lc.heads)
        self.post_attention_layernorm = RMSNorm(lc.hidden, lc.rms_eps)
        self.mlp = SwiGLU(lc.hidden, lc.ffn)

    def forward(self, x, cos, sin, probs=None):
        x = x + self.self_attn(self.input_layernorm(x), cos, sin, probs)
        return x + self.mlp(self.post_attention_layernorm(x))


class Llama(nn.Module):
    def __init__(self, lc):
        super().__init__()
        self.lc = lc
        self.embed_tokens = nn.Embedding(lc.vocab, lc.hidden)
        self.layers = nn.ModuleList([Layer(lc) for _ in range(lc.layers)])
        self.norm = RMSNorm(lc.hidden, lc.rms_eps)

    def forward(self, x, probs=None):
        """x: input embeddings [T, C] -> final-norm hidden states [T, C].
        probs: a list that receives the last layer's attention probabilities
        [heads, T, T] (training-only: lamem_train/relational.py)."""
        cos, sin = rope_cos_sin(self.lc.hidden // self.lc.heads, self.lc.rope_theta, torch.arange(x.shape[0]))
        last = len(self.layers) - 1
        for i, layer in enumerate(self.layers):
            x = layer(x, cos, sin, probs if i == last else None)
        return self.norm(x)
