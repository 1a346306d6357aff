#!/usr/bin/python3
# SPDX-License-Identifier: BSD-3-Clause
"""An independent PyTorch implementation of wbwam's Mixture-of-Transformers (model/mot.hpp) and of
its training loss (model/training_step.hpp), used as an autograd oracle by tests/oracle.

Usage: mot_torch.py WEIGHTS INPUTS OUTPUTS GRADS

  WEIGHTS  safetensors with the MoT parameters (wbwam names, F32 or F64)
  INPUTS   safetensors with the batch: "cfg" [heads, head_dim, F, H, W, B, freq_dim], "lambda" [2],
           "eps" [1], "theta" [1] and per sample b: "b<b>.{video, action, action_mask, text,
           proprio, eps_v, eps_a, mask}" and "b<b>.scalars" [sigma_v, sigma_a, w_v, w_a, has_video]
  OUTPUTS  written: "loss" [3] (total, video, action), "b<b>.v_video", "b<b>.v_action"
  GRADS    written: d loss / d parameter for every parameter of WEIGHTS, same names and shapes

The safetensors format is parsed and written by hand (8-byte little-endian header length, JSON
header, raw little-endian data); the computation runs in float64.
"""
import json
import math
import struct
import sys

import numpy as np
import torch

DTYPES = {"F64": np.float64, "F32": np.float32, "F16": np.float16, "BF16": None,
          "I64": np.int64, "I32": np.int32, "U8": np.uint8, "BOOL": np.bool_}


def read_safetensors(path):
    with open(path, "rb") as f:
        raw = f.read()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8:8 + n].decode("utf-8"))
    data = raw[8 + n:]
    out = {}
    for name, info in header.items():
        if name == "__metadata__":
            continue
        begin, end = info["data_offsets"]
        dt = DTYPES[info["dtype"]]
        arr = np.frombuffer(data[begin:end], dtype=np.dtype(dt).newbyteorder("<")).reshape(info["shape"])
        out[name] = torch.tensor(arr.astype(np.float64))
    return out


def write_safetensors(path, tensors):
    header, blobs, offset = {}, [], 0
    for name, t in tensors.items():
        arr = np.ascontiguousarray(t.detach().cpu().numpy().astype("<f8"))
        b = arr.tobytes()
        header[name] = {"dtype": "F64", "shape": list(arr.shape), "data_offsets": [offset, offset + len(b)]}
        blobs.append(b)
        offset += len(b)
    h = json.dumps(header).encode("utf-8")
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)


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
    def forward(self, video, grid, t_video, action, t_action, text, proprio, mask):
        frames, height, width = grid
        sv, f0, ta = video.shape[0], height * width, action.shape[0]
        ctx = torch.cat([text, self.lin(proprio, "proprio_embedding")], dim=0)
        ctx_v, ctx_a = self.mlp(ctx, "video.text_embedding"), self.mlp(ctx, "action.text_embedding")
        e_v, e0_v = self.time("video.", torch.tensor([0.0, t_video], dtype=torch.float64))
        e_a, e0_a = self.time("action.", torch.tensor([t_action], dtype=torch.float64))
        tt_v = torch.ones(sv, dtype=torch.long)
        tt_v[:f0] = 0
        tt_a = torch.zeros(ta, dtype=torch.long)
        rv, ra = self.rope_3d(frames, height, width), self.rope_1d(ta)
        xv, xa = self.lin(video, "video.patch_embedding"), self.lin(action, "action.action_embedding")
        for l in range(self.layers):
            nv, na = f"video.blocks.{l}", f"action.blocks.{l}"
            qv, kv, vv, cv = self.block_in(nv, xv, e0_v, tt_v, rv)
            qa, ka, va, cha = self.block_in(na, xa, e0_a, tt_a, ra)
            o = self.attend(torch.cat([qv, qa]), torch.cat([kv, ka]), torch.cat([vv, va]), mask)
            xv = self.block_out(nv, xv, o[:sv], cv, ctx_v)
            xa = self.block_out(na, xa, o[sv:], cha, ctx_a)
        base = self.p["video.head.modulation"].reshape(2, -1)
        shift, scale = (base[0] + e_v)[tt_v], (base[1] + e_v)[tt_v]
        out_v = self.lin(self.ln(xv) * (1 + scale) + shift, "video.head.head")
        out_a = self.lin(xa, "action.head")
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
    for b in range(batch):
        g = lambda k: inp[f"b{b}.{k}"]
        sig_v, sig_a, w_v, w_a, has_video = g("scalars").reshape(-1).tolist()
        x0, a0, am, eps_v, eps_a = g("video"), g("action"), g("action_mask"), g("eps_v"), g("eps_a")
        y_v = (1 - sig_v) * x0 + sig_v * eps_v
        y_v[:f0] = x0[:f0]
        u_v = eps_v - x0
        y_a = ((1 - sig_a) * a0 + sig_a * eps_a) * am
        u_a = (eps_a - a0) * am
        out_v, out_a = net.forward(y_v, (frames, height, width), 1000.0 * sig_v, y_a, 1000.0 * sig_a, g("text"),
                                   g("proprio"), g("mask") > 0.5)
        outputs[f"b{b}.v_video"] = out_v
        outputs[f"b{b}.v_action"] = out_a
        if has_video > 0.5:
            loss_v = loss_v + w_v * ((out_v[f0:] - u_v[f0:]) ** 2).mean() / batch
        loss_a = loss_a + w_a * ((out_a - u_a) ** 2).mean() / batch
    total = lam_v * loss_v + lam_a * loss_a
    total.backward()
    outputs["loss"] = torch.stack([total, loss_v, loss_a])
    write_safetensors(outputs_path, outputs)
    write_safetensors(grads_path, {n: (t.grad if t.grad is not None else torch.zeros_like(t)) for n, t in params.items()})


if __name__ == "__main__":
    main()
