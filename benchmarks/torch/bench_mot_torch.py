#!/usr/bin/python3
# SPDX-License-Identifier: BSD-3-Clause
"""PyTorch eager side of benchmarks/nn/bench_mot: the same Mixture-of-Transformers architecture
(model/mot.hpp; the autograd oracle tests/oracle/mot_torch.py is the per-sample reference of the
structure) and the same sizes, batched the way a PyTorch user would write it.

  (1) one training step at batch 16: forward, flow-matching MSE losses, backward, grad-norm clip, AdamW
  (2) a 20-step action-only Euler denoise at batch 1 against cached frame-0 video K/V (no_grad)

Usage: /usr/bin/python3 bench_mot_torch.py [--threads N] [--repeats R] [--only NAME]
Prints the median wall time of each (float32, eager mode) and, in parentheses, the median process CPU
time (the steadier figure when other jobs share the cores; compare with Google Benchmark's CPU column).
"""
import argparse
import math
import os
import statistics
import sys
import time

# Debian's torch is built with BLAS_INFO=generic, so torch.set_num_threads does not reach OpenBLAS,
# whose own pool would otherwise use every core for the larger products: pin it to --threads
# before torch loads it, so that "--threads 1" really is one thread.
_pre = argparse.ArgumentParser(add_help=False)
_pre.add_argument("--threads", type=int, default=1)
os.environ["OPENBLAS_NUM_THREADS"] = str(_pre.parse_known_args(sys.argv[1:])[0].threads)

import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402

VD, VF, AD, AF, HEADS, HD, LAYERS = 256, 1024, 128, 512, 4, 32, 4
LAT, ACT, PROP, TXT, FREQ = 48, 96, 96, 256, 256
FRAMES, H, W, TA, L = 3, 7, 7, 32, 16
EPS, THETA = 1e-6, 10000.0
INNER = HEADS * HD


def make_params(gen):
    p = {}

    def lin(name, i, o):
        bound = 1 / math.sqrt(i)
        p[name + ".weight"] = (torch.rand(o, i, generator=gen) * 2 - 1) * bound
        p[name + ".bias"] = (torch.rand(o, generator=gen) * 2 - 1) * bound

    def block(name, d, ffn):
        p[name + ".modulation"] = torch.randn(1, 6, d, generator=gen) / math.sqrt(d)
        for x in "qkv":
            lin(f"{name}.self_attn.{x}", d, INNER)
        lin(f"{name}.self_attn.o", INNER, d)
        p[name + ".self_attn.norm_q.weight"] = torch.ones(INNER)
        p[name + ".self_attn.norm_k.weight"] = torch.ones(INNER)
        p[name + ".norm3.weight"] = torch.ones(d)
        p[name + ".norm3.bias"] = torch.zeros(d)
        lin(f"{name}.cross_attn.q", d, INNER)
        lin(f"{name}.cross_attn.k", d, INNER)
        lin(f"{name}.cross_attn.v", d, INNER)
        lin(f"{name}.cross_attn.o", INNER, d)
        p[name + ".cross_attn.norm_q.weight"] = torch.ones(INNER)
        p[name + ".cross_attn.norm_k.weight"] = torch.ones(INNER)
        lin(name + ".ffn.0", d, ffn)
        lin(name + ".ffn.2", ffn, d)

    lin("video.patch_embedding", LAT, VD)
    lin("video.text_embedding.0", TXT, VD)
    lin("video.text_embedding.2", VD, VD)
    for pre, d in (("video.", VD), ("action.", AD)):
        lin(pre + "time_embedding.0", FREQ, d)
        lin(pre + "time_embedding.2", d, d)
        lin(pre + "time_projection.1", d, 6 * d)
    lin("action.action_embedding", ACT, AD)
    lin("action.text_embedding.0", TXT, AD)
    lin("action.text_embedding.2", AD, AD)
    lin("proprio_embedding", PROP, TXT)
    for l in range(LAYERS):
        block(f"video.blocks.{l}", VD, VF)
        block(f"action.blocks.{l}", AD, AF)
    p["video.head.modulation"] = torch.randn(1, 2, VD, generator=gen) / math.sqrt(VD)
    lin("video.head.head", VD, LAT)
    lin("action.head", AD, ACT)
    return p


def rope_angles(pos, dim):
    j = torch.arange(dim // 2, dtype=torch.float64)
    return pos.double().unsqueeze(-1) * THETA ** (-2.0 * j / dim)


def rope_tables():
    hw = 2 * (HD // 6)
    fd = HD - 2 * hw
    f, y, x = torch.meshgrid(torch.arange(FRAMES), torch.arange(H), torch.arange(W), indexing="ij")
    a3 = torch.cat([rope_angles(f.reshape(-1), fd), rope_angles(y.reshape(-1), hw), rope_angles(x.reshape(-1), hw)], 1)
    a1 = rope_angles(torch.arange(TA), HD)
    return (torch.cos(a3).float(), torch.sin(a3).float()), (torch.cos(a1).float(), torch.sin(a1).float())


class Mot:
    def __init__(self, p):
        self.p = p
        self.rope_v, self.rope_a = rope_tables()

    def lin(self, x, n):
        return F.linear(x, self.p[n + ".weight"], self.p[n + ".bias"])

    def rms(self, x, n):
        return x * torch.rsqrt(x.pow(2).mean(-1, keepdim=True) + EPS) * self.p[n + ".weight"]

    def mlp(self, x, n):
        return self.lin(F.gelu(self.lin(x, n + ".0"), approximate="tanh"), n + ".2")

    @staticmethod
    def rope(x, cs):  # x [B, S, heads·HD], interleaved pairs
        cos, sin = cs
        b, s, _ = x.shape
        x = x.view(b, s, HEADS, HD // 2, 2)
        a, c = x[..., 0], x[..., 1]
        cos, sin = cos[:s].unsqueeze(1), sin[:s].unsqueeze(1)
        return torch.stack([a * cos - c * sin, a * sin + c * cos], -1).view(b, s, INNER)

    @staticmethod
    def heads(x):
        b, s, _ = x.shape
        return x.view(b, s, HEADS, HD).transpose(1, 2)

    def sdpa(self, q, k, v, bias=None):
        att = self.heads(q) @ self.heads(k).transpose(-1, -2) / math.sqrt(HD)
        if bias is not None:
            att = att + bias
        o = torch.softmax(att, -1) @ self.heads(v)
        b, _, s, _ = o.shape
        return o.transpose(1, 2).reshape(b, s, INNER)

    def sinusoid(self, t):
        half = FREQ // 2
        w = 10000.0 ** (-torch.arange(half, dtype=torch.float64) / half)
        a = t.double().unsqueeze(-1) * w
        return torch.cat([torch.cos(a), torch.sin(a)], -1).float()

    def time(self, pre, t):
        e = self.lin(F.silu(self.lin(self.sinusoid(t), pre + "time_embedding.0")), pre + "time_embedding.2")
        return e, self.lin(F.silu(e), pre + "time_projection.1")

    def context(self, text, proprio):
        ctx = torch.cat([text, self.lin(proprio, "proprio_embedding")], 1)
        return self.mlp(ctx, "video.text_embedding"), self.mlp(ctx, "action.text_embedding")

    def block_in(self, n, x, m, rope):  # m [B, S or 1, 6, D]
        u = F.layer_norm(x, (x.shape[-1],), eps=EPS) * (1 + m[:, :, 1]) + m[:, :, 0]
        q = self.rope(self.rms(self.lin(u, n + ".self_attn.q"), n + ".self_attn.norm_q"), rope)
        k = self.rope(self.rms(self.lin(u, n + ".self_attn.k"), n + ".self_attn.norm_k"), rope)
        return q, k, self.lin(u, n + ".self_attn.v")

    def context_kv(self, n, ctx):  # the cross-attention K/V of a context (constant over a chunk)
        c = n + ".cross_attn"
        return self.rms(self.lin(ctx, c + ".k"), c + ".norm_k"), self.lin(ctx, c + ".v")

    def block_out(self, n, x, a, m, ctx, ctx_kv=None):
        x = x + self.lin(a, n + ".self_attn.o") * m[:, :, 2]
        h = F.layer_norm(x, (x.shape[-1],), self.p[n + ".norm3.weight"], self.p[n + ".norm3.bias"], EPS)
        c = n + ".cross_attn"
        ck, cv = ctx_kv if ctx_kv is not None else self.context_kv(n, ctx)
        x = x + self.lin(self.sdpa(self.rms(self.lin(h, c + ".q"), c + ".norm_q"), ck, cv), c + ".o")
        u = F.layer_norm(x, (x.shape[-1],), eps=EPS) * (1 + m[:, :, 4]) + m[:, :, 3]
        return x + self.mlp(u, n + ".ffn") * m[:, :, 5]

    def mods(self, n, e0, tt):  # e0 [B, rows, 6D] → per-token [B, S, 6, D]
        d = e0.shape[-1] // 6
        m = (e0 + self.p[n + ".modulation"].reshape(1, 1, -1)).view(e0.shape[0], -1, 6, d)
        return m[:, tt]

    def forward(self, yv, t_v, ya, t_a, text, proprio, bias):
        b, sv = yv.shape[:2]
        f0 = H * W
        ctx_v, ctx_a = self.context(text, proprio)
        tv = torch.stack([torch.zeros_like(t_v), t_v], 1)  # [B, 2]
        e_v, e0_v = self.time("video.", tv)
        _, e0_a = self.time("action.", t_a.unsqueeze(1))
        tt_v = torch.ones(sv, dtype=torch.long)
        tt_v[:f0] = 0
        tt_a = torch.zeros(ya.shape[1], dtype=torch.long)
        xv, xa = self.lin(yv, "video.patch_embedding"), self.lin(ya, "action.action_embedding")
        for l in range(LAYERS):
            nv, na = f"video.blocks.{l}", f"action.blocks.{l}"
            mv, ma = self.mods(nv, e0_v, tt_v), self.mods(na, e0_a, tt_a)
            qv, kv, vv = self.block_in(nv, xv, mv, self.rope_v)
            qa, ka, va = self.block_in(na, xa, ma, self.rope_a)
            o = self.sdpa(torch.cat([qv, qa], 1), torch.cat([kv, ka], 1), torch.cat([vv, va], 1), bias)
            xv = self.block_out(nv, xv, o[:, :sv], mv, ctx_v)
            xa = self.block_out(na, xa, o[:, sv:], ma, ctx_a)
        hm = self.p["video.head.modulation"].view(1, 1, 2, VD) + e_v.unsqueeze(2)  # [B, 2 rows, 2, D]
        hm = hm[:, tt_v]
        out_v = self.lin(F.layer_norm(xv, (VD,), eps=EPS) * (1 + hm[:, :, 1]) + hm[:, :, 0], "video.head.head")
        return out_v, self.lin(xa, "action.head")

    def prefill(self, frame0, text, proprio):  # batch 1: per-layer frame-0 K/V at t = 0
        ctx_v, ctx_a = self.context(text, proprio)
        _, e0 = self.time("video.", torch.zeros(1, 1))
        tt = torch.zeros(frame0.shape[1], dtype=torch.long)
        x = self.lin(frame0, "video.patch_embedding")
        cos, sin = self.rope_v
        rope0 = (cos[: H * W], sin[: H * W])
        cache = []
        for l in range(LAYERS):
            n = f"video.blocks.{l}"
            m = self.mods(n, e0, tt)
            q, k, v = self.block_in(n, x, m, rope0)
            cache.append((k, v))
            x = self.block_out(n, x, self.sdpa(q, k, v), m, ctx_v)
        # the action blocks' text cross-attention K/V, once per chunk (as wbwam's action_cache)
        ctx_kv = [self.context_kv(f"action.blocks.{l}", ctx_a) for l in range(LAYERS)]
        return cache, (ctx_a, ctx_kv)

    def action_step(self, cache, ctx, a, t):
        ctx_a, ctx_kv = ctx
        _, e0 = self.time("action.", torch.full((1, 1), t))
        tt = torch.zeros(a.shape[1], dtype=torch.long)
        x = self.lin(a, "action.action_embedding")
        for l in range(LAYERS):
            n = f"action.blocks.{l}"
            m = self.mods(n, e0, tt)
            q, k, v = self.block_in(n, x, m, self.rope_a)
            kc, vc = cache[l]
            x = self.block_out(n, x, self.sdpa(q, torch.cat([kc, k], 1), torch.cat([vc, v], 1)), m, ctx_a, ctx_kv[l])
        return self.lin(x, "action.head")


def joint_bias():
    sv, f0, s = FRAMES * H * W, H * W, FRAMES * H * W + TA
    allow = torch.zeros(s, s, dtype=torch.bool)
    allow[:sv, :sv] = True
    allow[:f0, :] = False
    allow[:f0, :f0] = True
    allow[sv:, sv:] = True
    allow[sv:, :f0] = True  # first-frame access (the deployment default)
    return torch.zeros(s, s).masked_fill(~allow, float("-inf"))


def median_time(fn, repeats, warmup=1):
    """Median wall and process-CPU times (s); on a busy machine the CPU time is the steadier one."""
    for _ in range(warmup):
        fn()
    ts, cs = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        ts.append(time.perf_counter() - t0)
        cs.append(time.process_time() - c0)
    return statistics.median(ts), statistics.median(cs)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--only", default="", help="run only the measures whose name contains this")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    gen = torch.Generator().manual_seed(1)
    params = make_params(gen)
    for t in params.values():
        t.requires_grad_(True)
    net = Mot(params)
    opt = torch.optim.AdamW(list(params.values()), lr=1e-4, weight_decay=0.01)
    bias = joint_bias()
    B, sv, f0 = 16, FRAMES * H * W, H * W
    x0 = torch.randn(B, sv, LAT, generator=gen)
    a0 = torch.randn(B, TA, ACT, generator=gen)
    text = torch.randn(B, L, TXT, generator=gen)
    proprio = torch.randn(B, 1, PROP, generator=gen)

    def train_step():
        sig_v, sig_a = torch.rand(B, generator=gen), torch.rand(B, generator=gen)
        ev, ea = torch.randn(B, sv, LAT, generator=gen), torch.randn(B, TA, ACT, generator=gen)
        yv = (1 - sig_v.view(B, 1, 1)) * x0 + sig_v.view(B, 1, 1) * ev
        yv[:, :f0] = x0[:, :f0]
        ya = (1 - sig_a.view(B, 1, 1)) * a0 + sig_a.view(B, 1, 1) * ea
        opt.zero_grad(set_to_none=True)
        out_v, out_a = net.forward(yv, 1000 * sig_v, ya, 1000 * sig_a, text, proprio, bias)
        loss = ((out_v[:, f0:] - (ev - x0)[:, f0:]) ** 2).mean() + ((out_a - (ea - a0)) ** 2).mean()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params.values(), 1.0)
        opt.step()

    frame0 = torch.randn(1, f0, LAT, generator=gen)
    text1, proprio1 = text[:1], proprio[:1]
    noise = torch.randn(1, TA, ACT, generator=gen)
    sigma = [5.0 * (1 - k / 20) / (1 + 4.0 * (1 - k / 20)) for k in range(21)]

    with torch.no_grad():
        cache, ctx_a = net.prefill(frame0, text1, proprio1)

    def denoise():
        with torch.no_grad():
            a = noise.clone()
            for k in range(20):
                a = a + (sigma[k + 1] - sigma[k]) * net.action_step(cache, ctx_a, a, 1000.0 * sigma[k])

    def prefill_and_denoise():
        with torch.no_grad():
            c, ca = net.prefill(frame0, text1, proprio1)
            a = noise.clone()
            for k in range(20):
                a = a + (sigma[k + 1] - sigma[k]) * net.action_step(c, ca, a, 1000.0 * sigma[k])

    n_params = sum(t.numel() for t in params.values())
    print(f"torch {torch.__version__}, threads {torch.get_num_threads()} (OPENBLAS_NUM_THREADS "
          f"{os.environ['OPENBLAS_NUM_THREADS']}), {n_params / 1e6:.2f} M parameters")
    for name, fn, reps in (("training_step_batch16", train_step, args.repeats),
                           ("denoise20_cached", denoise, 4 * args.repeats),
                           ("prefill_and_denoise20", prefill_and_denoise, 4 * args.repeats)):
        if args.only not in name:
            continue
        wall, cpu = median_time(fn, reps)
        print(f"{name}_ms {1e3 * wall:.2f} (cpu {1e3 * cpu:.2f})")


if __name__ == "__main__":
    main()
