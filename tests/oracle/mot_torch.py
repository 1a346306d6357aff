#!/usr/bin/python3
# SPDX-License-Identifier: BSD-3-Clause
"""An independent PyTorch implementation of wbwam's Mixture-of-Transformers (model/mot.hpp) and of
its training loss (model/training_step.hpp), used as an autograd oracle by tests/oracle.

Usage: mot_torch.py WEIGHTS INPUTS OUTPUTS GRADS

  WEIGHTS  safetensors with the MoT parameters (wbwam names, F32 or F64)
  INPUTS   safetensors with the batch: "cfg" [heads, head_dim, F, H, W, B, freq_dim], "lambda" [2],
           "eps" [1], "theta" [1] and per sample b: "b<b>.{action, action_mask, text, proprio, eps_a,
           mask}", "b<b>.scalars" [sigma_v, sigma_a, w_v, w_a, has_video, teacher_forced, sigma_c];
           with video "b<b>.{video, eps_v}", teacher-forced "b<b>.cond" (the conditioning branch).
           A sample without video runs no video tokens (mask [T, T]); a teacher-forced one runs the
           video expert on [noisy; conditioning] (frames >= 1 at t_v and 1000·sigma_c, frame 0 of both at
           t = 0, the clip's RoPE positions for both; mask [2·Sv + T]²), the video loss on the noisy branch.
  OUTPUTS  written: "loss" [3] (total, video, action), "b<b>.v_video", "b<b>.v_action", "b<b>.d_text"
  GRADS    written: d loss / d parameter for every parameter of WEIGHTS, same names and shapes

The safetensors files go through tools/pt_to_safetensors.py's reader and writer (by hand: 8-byte header length, JSON
header, raw little-endian data); the computation runs in float64.
"""
import math
import os
import sys

import torch

# The safetensors reader and writer of tools/pt_to_safetensors.py (one implementation, by hand:
# 8-byte little-endian header length, JSON header, raw little-endian data); every tensor here is F64.
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools"))
import pt_to_safetensors as _st  # noqa: E402


def read_safetensors(path):
    tensors, _ = _st.read_safetensors(path)
    return {name: t.to(torch.float64) for name, t in tensors.items()}


def write_safetensors(path, tensors):
    _st.write_safetensors(path, {name: t.detach().to(torch.float64) for name, t in tensors.items()}, {})


class Net:
    def __init__(self, params, heads, head_dim, eps, theta, freq_dim):
        self.p = params
        self.heads, self.head_dim, self.eps, self.theta, self.freq_dim = heads, head_dim, eps, theta, freq_dim
        self.layers = 0
        while f"video.blocks.{self.layers}.modulation" in params:
            self.layers += 1

    # --- primitives -------------------------------------------------------------------------
    def lin(self, x, name, bias=True):
        y = x @ self.p[name + ".weight"].t()
        return y + self.p[name + ".bias"] if bias and (name + ".bias") in self.p else y

    def ln(self, x, name=None):
        d = x.shape[-1]
        if name is None:
            return torch.nn.functional.layer_norm(x, (d,), eps=self.eps)
        return torch.nn.functional.layer_norm(x, (d,), self.p[name + ".weight"], self.p[name + ".bias"], eps=self.eps)

    def rms(self, x, name):
        return x * torch.rsqrt(x.pow(2).mean(-1, keepdim=True) + self.eps) * self.p[name + ".weight"]

    def mlp(self, x, name):  # Linear → GELU(tanh) → Linear
        return self.lin(torch.nn.functional.gelu(self.lin(x, name + ".0"), approximate="tanh"), name + ".2")

    def rope(self, x, angles):  # x [S, heads·hd], angles [S, hd/2]; pairs (2i, 2i+1) as complex numbers
        s = x.shape[0]
        xc = torch.view_as_complex(x.reshape(s, self.heads, self.head_dim // 2, 2).contiguous())
        rot = torch.polar(torch.ones_like(angles), angles).unsqueeze(1)
        return torch.view_as_real(xc * rot).reshape(s, self.heads * self.head_dim)

    def attend(self, q, k, v, mask=None):
        s_q, s_k, h, d = q.shape[0], k.shape[0], self.heads, self.head_dim
        qh = q.reshape(s_q, h, d).transpose(0, 1)
        kh = k.reshape(s_k, h, d).transpose(0, 1)
        vh = v.reshape(s_k, h, d).transpose(0, 1)
        scores = qh @ kh.transpose(1, 2) / math.sqrt(d)
        if mask is not None:
            scores = scores.masked_fill(~mask.unsqueeze(0), float("-inf"))
        return (torch.softmax(scores, dim=-1) @ vh).transpose(0, 1).reshape(s_q, h * d)

    def freqs(self, pos, dim):  # [S] positions → [S, dim/2] angles pos·θ^(−2j/dim)
        j = torch.arange(dim // 2, dtype=torch.float64)
        return pos.unsqueeze(1) * self.theta ** (-2.0 * j / dim)

    def rope_1d(self, n):
        return self.freqs(torch.arange(n, dtype=torch.float64), self.head_dim)

    def rope_3d(self, frames, height, width):
        # WB-WAM wan_video_dit.py precompute_freqs_cis_3d: frame d - 2*(d//3), height = width = d//3
        # (even for d % 6 in {0, 2}, the head sizes the reference runs; the oracle test uses d = 8: 4/2/2).
        hw = self.head_dim // 3
        fd = self.head_dim - 2 * hw
        assert hw % 2 == 0 and fd % 2 == 0, f"head_dim {self.head_dim}: the reference's 3-D RoPE split is odd"
        f, y, x = torch.meshgrid(torch.arange(frames), torch.arange(height), torch.arange(width), indexing="ij")
        f, y, x = (a.reshape(-1).double() for a in (f, y, x))
        return torch.cat([self.freqs(f, fd), self.freqs(y, hw), self.freqs(x, hw)], dim=1)

    def sinusoid(self, t):  # [N] → [N, freq_dim], cos first
        half = self.freq_dim // 2
        w = 10000.0 ** (-torch.arange(half, dtype=torch.float64) / half)
        a = t.unsqueeze(1) * w
        return torch.cat([torch.cos(a), torch.sin(a)], dim=1)

    def time(self, prefix, t):
        e = self.lin(torch.nn.functional.silu(self.lin(self.sinusoid(t), prefix + "time_embedding.0")),
                     prefix + "time_embedding.2")
        e0 = self.lin(torch.nn.functional.silu(e), prefix + "time_projection.1")
        return e, e0

    # --- one expert's halves of a block ------------------------------------------------------
    def block_in(self, name, x, e0, tt, angles):
        d = x.shape[1]
        m = (e0 + self.p[name + ".modulation"].reshape(1, -1))[tt]  # per token [S, 6D]
        chunk = [m[:, i * d:(i + 1) * d] for i in range(6)]
        u = self.ln(x) * (1 + chunk[1]) + chunk[0]
        q = self.rope(self.rms(self.lin(u, name + ".self_attn.q"), name + ".self_attn.norm_q"), angles)
        k = self.rope(self.rms(self.lin(u, name + ".self_attn.k"), name + ".self_attn.norm_k"), angles)
        v = self.lin(u, name + ".self_attn.v")
        return q, k, v, chunk

    def block_out(self, name, x, a, chunk, ctx):
        x1 = x + self.lin(a, name + ".self_attn.o") * chunk[2]
        h = self.ln(x1, name + ".norm3")
        ca = name + ".cross_attn"
        q = self.rms(self.lin(h, ca + ".q"), ca + ".norm_q")
        k = self.rms(self.lin(ctx, ca + ".k"), ca + ".norm_k")
        v = self.lin(ctx, ca + ".v")
        x2 = x1 + self.lin(self.attend(q, k, v), ca + ".o")
        u = self.ln(x2) * (1 + chunk[4]) + chunk[3]
        return x2 + self.mlp(u, name + ".ffn") * chunk[5]

    # --- the joint forward of one sample -----------------------------------------------------
    def forward(self, branches, grid, action, t_action, text, proprio, mask):
        """branches: a list of (latents [Sv, C], t of frames >= 1) — none (no video), one (the joint
        forward) or two (teacher forcing: noisy, conditioning); returns v_video [n·Sv, C], v_action."""
        frames, height, width = grid
        f0, ta = height * width, action.shape[0]
        ctx = torch.cat([text, self.lin(proprio, "proprio_embedding")], dim=0)
        ctx_a = self.mlp(ctx, "action.text_embedding")
        e_a, e0_a = self.time("action.", torch.tensor([t_action], dtype=torch.float64))
        tt_a = torch.zeros(ta, dtype=torch.long)
        ra = self.rope_1d(ta)
        xa = self.lin(action, "action.action_embedding")
        video = len(branches) > 0
        if video:
            ctx_v = self.mlp(ctx, "video.text_embedding")
            times = [0.0] + [t for _, t in branches]
            e_v, e0_v = self.time("video.", torch.tensor(times, dtype=torch.float64))
            tts = []
            for k, (lat, _) in enumerate(branches):
                tt = torch.full((lat.shape[0],), k + 1, dtype=torch.long)
                tt[:f0] = 0
                tts.append(tt)
            tt_v = torch.cat(tts)
            rv = torch.cat([self.rope_3d(frames, height, width)] * len(branches))
            xv = self.lin(torch.cat([lat for lat, _ in branches]), "video.patch_embedding")
            sv = xv.shape[0]
        else:
            sv = 0
        for l in range(self.layers):
            nv, na = f"video.blocks.{l}", f"action.blocks.{l}"
            qa, ka, va, cha = self.block_in(na, xa, e0_a, tt_a, ra)
            if video:
                qv, kv, vv, cv = self.block_in(nv, xv, e0_v, tt_v, rv)
                o = self.attend(torch.cat([qv, qa]), torch.cat([kv, ka]), torch.cat([vv, va]), mask)
                xv = self.block_out(nv, xv, o[:sv], cv, ctx_v)
            else:
                o = self.attend(qa, ka, va, mask)
            xa = self.block_out(na, xa, o[sv:], cha, ctx_a)
        out_a = self.lin(xa, "action.head")
        if not video:
            return torch.zeros((0, self.p["video.head.head.weight"].shape[0]), dtype=torch.float64), out_a
        base = self.p["video.head.modulation"].reshape(2, -1)
        shift, scale = (base[0] + e_v)[tt_v], (base[1] + e_v)[tt_v]
        out_v = self.lin(self.ln(xv) * (1 + scale) + shift, "video.head.head")
        return out_v, out_a


def main():
    weights_path, inputs_path, outputs_path, grads_path = sys.argv[1:5]
    torch.set_default_dtype(torch.float64)
    params = read_safetensors(weights_path)
    for t in params.values():
        t.requires_grad_(True)
    inp = read_safetensors(inputs_path)
    heads, head_dim, frames, height, width, batch, freq_dim = (int(v) for v in inp["cfg"].reshape(-1).tolist())
    lam_v, lam_a = inp["lambda"].reshape(-1).tolist()
    net = Net(params, heads, head_dim, float(inp["eps"].reshape(-1)[0]), float(inp["theta"].reshape(-1)[0]), freq_dim)
    f0 = height * width
    loss_v = torch.zeros((), dtype=torch.float64)
    loss_a = torch.zeros((), dtype=torch.float64)
    outputs = {}
    texts = []
    for b in range(batch):
        g = lambda k: inp[f"b{b}.{k}"]
        sig_v, sig_a, w_v, w_a, has_video, teacher_forced, sig_c = g("scalars").reshape(-1).tolist()
        a0, am, eps_a = g("action"), g("action_mask"), g("eps_a")
        text = g("text").clone().requires_grad_(True)
        texts.append(text)
        branches = []
        if has_video > 0.5:
            x0, eps_v = g("video"), g("eps_v")
            y_v = (1 - sig_v) * x0 + sig_v * eps_v
            y_v[:f0] = x0[:f0]
            u_v = eps_v - x0
            branches.append((y_v, 1000.0 * sig_v))
            if teacher_forced > 0.5:
                branches.append((g("cond"), 1000.0 * sig_c))
        y_a = ((1 - sig_a) * a0 + sig_a * eps_a) * am
        u_a = (eps_a - a0) * am
        out_v, out_a = net.forward(branches, (frames, height, width), y_a, 1000.0 * sig_a, text, g("proprio"),
                                   g("mask") > 0.5)
        outputs[f"b{b}.v_video"] = out_v
        outputs[f"b{b}.v_action"] = out_a
        if has_video > 0.5:
            sv = y_v.shape[0]
            loss_v = loss_v + w_v * ((out_v[f0:sv] - u_v[f0:]) ** 2).mean() / batch
        loss_a = loss_a + w_a * ((out_a - u_a) ** 2).mean() / batch
    total = lam_v * loss_v + lam_a * loss_a
    total.backward()
    for b, text in enumerate(texts):
        outputs[f"b{b}.d_text"] = text.grad
    outputs["loss"] = torch.stack([total, loss_v, loss_a])
    write_safetensors(outputs_path, outputs)
    write_safetensors(grads_path, {n: (t.grad if t.grad is not None else torch.zeros_like(t)) for n, t in params.items()})


if __name__ == "__main__":
    main()
