#!/usr/bin/python3
# SPDX-License-Identifier: BSD-3-Clause
"""A miniature of the official WB-WAM module tree (WB-WaM/WB-WAM-Official, training/src/wbwam/models/
wan22/: WanVideoDiT and DiTBlock in wan_video_dit.py, ActionDiT in action_dit.py, MoT in mot.py, the
proprio encoder of WBWAM in wbwam.py), with the same module names and nesting so that its
state_dict has the official keys and shapes, and the official joint forward (video tokens by the
Conv3d patch embedding, per-token time modulation, one attention over [video; action] per layer,
the head's (kt, kh, kw, c) output unpatchified to [C, T, H, W]). Written from the official
structure for tests/interop; no official code is copied. Runs in float64 (the RMSNorm computes in
the input dtype rather than casting to float32), so that it is the reference for wbwam in float.

  official_miniature.py make CFG.json INPUTS.safetensors PAYLOAD.pt OUTPUTS.safetensors
      builds the miniature of the config (the official `model` section), draws its weights
      (torch seed 7, float32), saves them as WBWAM.save_checkpoint does, and writes the joint
      forward of the inputs ("latents" [C, T, H, W], "action" [Ta, A], "text" [L, text_dim],
      "proprio" [P], "t" [t_video, t_action], "mask" [S, S], 1 = may attend) as "v_video"
      [C, T, H, W] and "v_action" [Ta, A], and the first-frame inference ("infer" [steps, shift]) of
      frame 0 of the latents from "noise" [Ta, A] as "chunk" [Ta, A].
  official_miniature.py check CFG.json PAYLOAD.pt EXPORTED.pt
      loads EXPORTED.pt into a fresh miniature with load_state_dict(strict=True), as
      WBWAM.load_checkpoint does, and exits 0 iff every tensor equals PAYLOAD.pt's bit for bit.
"""
import json
import math
import os
import sys

import torch
import torch.nn as nn


# The safetensors reader and writer of tools/pt_to_safetensors.py (one implementation, by hand:
# 8-byte little-endian header length, JSON header, raw little-endian data); every tensor here is F64.
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools"))
import pt_to_safetensors as _st  # noqa: E402


def read_safetensors(path):
    tensors, _ = _st.read_safetensors(path)
    return {name: t.to(torch.float64) for name, t in tensors.items()}


def write_safetensors(path, tensors):
    _st.write_safetensors(path, {name: t.detach().to(torch.float64) for name, t in tensors.items()}, {})


# --- the module tree (official names) --------------------------------------------------------
class RMSNorm(nn.Module):
    def __init__(self, dim, eps):
        super().__init__()
        self.eps = eps
        self.weight = nn.Parameter(torch.ones(dim))

    def forward(self, x):
        return x * torch.rsqrt(x.pow(2).mean(dim=-1, keepdim=True) + self.eps) * self.weight


class SelfAttention(nn.Module):  # q, k, v, o, norm_q, norm_k
    def __init__(self, dim, head_dim, heads, eps):
        super().__init__()
        inner = heads * head_dim
        self.num_heads = heads
        self.q, self.k, self.v = nn.Linear(dim, inner), nn.Linear(dim, inner), nn.Linear(dim, inner)
        self.o = nn.Linear(inner, dim)
        self.norm_q, self.norm_k = RMSNorm(inner, eps), RMSNorm(inner, eps)


class CrossAttention(SelfAttention):
    pass


class GateModule(nn.Module):
    def forward(self, x, gate, residual):
        return x + gate * residual


class DiTBlock(nn.Module):
    def __init__(self, dim, head_dim, heads, ffn_dim, eps):
        super().__init__()
        self.num_heads = heads
        self.self_attn = SelfAttention(dim, head_dim, heads, eps)
        self.cross_attn = CrossAttention(dim, head_dim, heads, eps)
        self.norm1 = nn.LayerNorm(dim, eps=eps, elementwise_affine=False)
        self.norm2 = nn.LayerNorm(dim, eps=eps, elementwise_affine=False)
        self.norm3 = nn.LayerNorm(dim, eps=eps)
        self.ffn = nn.Sequential(nn.Linear(dim, ffn_dim), nn.GELU(approximate="tanh"), nn.Linear(ffn_dim, dim))
        self.modulation = nn.Parameter(torch.randn(1, 6, dim) / dim ** 0.5)
        self.gate = GateModule()


class Head(nn.Module):
    def __init__(self, dim, out_dim, patch_size, eps):
        super().__init__()
        self.norm = nn.LayerNorm(dim, eps=eps, elementwise_affine=False)
        self.head = nn.Linear(dim, out_dim * math.prod(patch_size))
        self.modulation = nn.Parameter(torch.randn(1, 2, dim) / dim ** 0.5)


class WanVideoDiT(nn.Module):
    def __init__(self, c):
        super().__init__()
        d = c["hidden_dim"]
        self.hidden_dim, self.freq_dim, self.patch_size = d, c["freq_dim"], tuple(c["patch_size"])
        self.num_heads, self.attn_head_dim = c["num_heads"], c["attn_head_dim"]
        self.patch_embedding = nn.Conv3d(c["in_dim"], d, kernel_size=self.patch_size, stride=self.patch_size)
        self.text_embedding = nn.Sequential(nn.Linear(c["text_dim"], d), nn.GELU(approximate="tanh"), nn.Linear(d, d))
        self.time_embedding = nn.Sequential(nn.Linear(c["freq_dim"], d), nn.SiLU(), nn.Linear(d, d))
        self.time_projection = nn.Sequential(nn.SiLU(), nn.Linear(d, d * 6))
        self.blocks = nn.ModuleList([DiTBlock(d, c["attn_head_dim"], c["num_heads"], c["ffn_dim"], c["eps"])
                                     for _ in range(c["num_layers"])])
        self.head = Head(d, c["out_dim"], self.patch_size, c["eps"])


class ActionDiT(nn.Module):
    def __init__(self, c):
        super().__init__()
        d = c["hidden_dim"]
        self.hidden_dim, self.freq_dim = d, c["freq_dim"]
        self.num_heads, self.attn_head_dim = c["num_heads"], c["attn_head_dim"]
        self.action_encoder = nn.Linear(c["action_dim"], d)
        self.text_embedding = nn.Sequential(nn.Linear(c["text_dim"], d), nn.GELU(approximate="tanh"), nn.Linear(d, d))
        self.time_embedding = nn.Sequential(nn.Linear(c["freq_dim"], d), nn.SiLU(), nn.Linear(d, d))
        self.time_projection = nn.Sequential(nn.SiLU(), nn.Linear(d, d * 6))
        self.blocks = nn.ModuleList([DiTBlock(d, c["attn_head_dim"], c["num_heads"], c["ffn_dim"], c["eps"])
                                     for _ in range(c["num_layers"])])
        self.head = nn.Linear(d, c["action_dim"])


class MoT(nn.Module):
    def __init__(self, mixtures):
        super().__init__()
        self.mixtures = nn.ModuleDict(mixtures)


class WBWAMMiniature(nn.Module):
    def __init__(self, model_cfg):
        super().__init__()
        self.video_expert = WanVideoDiT(model_cfg["video_dit_config"])
        self.action_expert = ActionDiT(model_cfg["action_dit_config"])
        self.mot = MoT({"video": self.video_expert, "action": self.action_expert})
        self.proprio_encoder = nn.Linear(model_cfg["proprio_dim"], model_cfg["video_dit_config"]["text_dim"])

    def payload(self):  # WBWAM.save_checkpoint
        return {"mot": self.mot.state_dict(), "step": 1, "torch_dtype": "torch.float32",
                "proprio_encoder": self.proprio_encoder.state_dict()}


# --- the official forward ----------------------------------------------------------------------
def sinusoid(dim, position):  # cos first, 10000^(-j/(dim/2))
    s = torch.outer(position.double(), torch.pow(10000, -torch.arange(dim // 2, dtype=torch.float64).div(dim // 2)))
    return torch.cat([torch.cos(s), torch.sin(s)], dim=1)


def freqs_1d(dim, end, theta=10000.0):
    f = 1.0 / (theta ** (torch.arange(0, dim, 2)[: dim // 2].double() / dim))
    f = torch.outer(torch.arange(end).double(), f)
    return torch.polar(torch.ones_like(f), f)


def rope(x, freqs, heads):  # x [B, S, heads*hd], freqs [S, 1, hd/2] complex
    b, s, _ = x.shape
    xc = torch.view_as_complex(x.reshape(b, s, heads, -1, 2).contiguous())
    return torch.view_as_real(xc * freqs).flatten(2)


def attention(q, k, v, heads, mask=None):
    b, sq, _ = q.shape
    sk = k.shape[1]
    qh, kh, vh = (t.view(b, t.shape[1], heads, -1).transpose(1, 2) for t in (q, k, v))
    scores = qh @ kh.transpose(-1, -2) / math.sqrt(qh.shape[-1])
    if mask is not None:
        scores = scores.masked_fill(~mask, float("-inf"))
    return (torch.softmax(scores, dim=-1) @ vh).transpose(1, 2).reshape(b, sq, -1)


def modulate(x, shift, scale):
    return x * (1 + scale) + shift


def split_modulation(blk, t_mod, per_token):  # MoT._split_modulation
    chunks = (blk.modulation + t_mod).chunk(6, dim=2 if per_token else 1)
    return [c_.squeeze(2) for c_ in chunks] if per_token else list(chunks)


def expert_qkv(blk, x, chunks, freqs):  # MoT._build_expert_attention_io
    u = modulate(blk.norm1(x), chunks[0], chunks[1])
    return (rope(blk.self_attn.norm_q(blk.self_attn.q(u)), freqs, blk.num_heads),
            rope(blk.self_attn.norm_k(blk.self_attn.k(u)), freqs, blk.num_heads), blk.self_attn.v(u))


def expert_post(blk, x, mixed, chunks, ctx):  # MoT._apply_expert_post_block
    x = blk.gate(x, chunks[2], blk.self_attn.o(mixed))
    ca = blk.cross_attn
    h3 = blk.norm3(x)
    x = x + ca.o(attention(ca.norm_q(ca.q(h3)), ca.norm_k(ca.k(ctx)), ca.v(ctx), ca.num_heads))
    return blk.gate(x, chunks[5], blk.ffn(modulate(blk.norm2(x), chunks[3], chunks[4])))


def context(m, text, proprio):  # WBWAM._append_proprio_to_context
    return torch.cat([text, m.proprio_encoder(proprio.unsqueeze(1))], dim=1)


def video_pre(ve, latents, t_video, ctx):  # WanVideoDiT.pre_dit: per-token timesteps, frame 0 at t = 0
    x = ve.patch_embedding(latents)  # [1, D, f, h, w]
    f, h, w = x.shape[2:]
    tt = torch.full((1, f, h * w), float(t_video), dtype=torch.float64)
    tt[:, 0, :] = 0
    tv = ve.time_embedding(sinusoid(ve.freq_dim, tt.reshape(-1))).reshape(1, -1, ve.hidden_dim)
    tmv = ve.time_projection(tv).unflatten(2, (6, ve.hidden_dim))
    xv = x.permute(0, 2, 3, 4, 1).reshape(1, -1, ve.hidden_dim)
    d = ve.attn_head_dim
    ff, fh, fw = freqs_1d(d - 2 * (d // 3), 64), freqs_1d(d // 3, 64), freqs_1d(d // 3, 64)
    fv = torch.cat([ff[:f].view(f, 1, 1, -1).expand(f, h, w, -1), fh[:h].view(1, h, 1, -1).expand(f, h, w, -1),
                    fw[:w].view(1, 1, w, -1).expand(f, h, w, -1)], dim=-1).reshape(f * h * w, 1, -1)
    return xv, tv, tmv, fv, ve.text_embedding(ctx), (f, h, w)


def action_pre(ae, action, t_action, ctx):  # ActionDiT.prepare
    ta = ae.time_embedding(sinusoid(ae.freq_dim, torch.tensor([float(t_action)], dtype=torch.float64)))
    tma = ae.time_projection(ta).unflatten(1, (6, ae.hidden_dim))
    fa = freqs_1d(ae.attn_head_dim, 64)[: action.shape[1]].view(action.shape[1], 1, -1)
    return ae.action_encoder(action), tma, fa, ae.text_embedding(ctx)


def joint_forward(m, latents, action, text, proprio, t_video, t_action, mask):
    ve, ae = m.mot.mixtures["video"], m.mot.mixtures["action"]
    ctx = context(m, text, proprio)
    xv, tv, tmv, fv, ctxv, (f, h, w) = video_pre(ve, latents, t_video, ctx)
    xa, tma, fa, ctxa = action_pre(ae, action, t_action, ctx)
    sv = xv.shape[1]
    for vb, ab in zip(ve.blocks, ae.blocks):  # MoT: per-expert q/k/v, one attention, per-expert post
        cv, ca_ = split_modulation(vb, tmv, True), split_modulation(ab, tma, False)
        qv, kv, vv = expert_qkv(vb, xv, cv, fv)
        qa, ka, va = expert_qkv(ab, xa, ca_, fa)
        mixed = attention(torch.cat([qv, qa], 1), torch.cat([kv, ka], 1), torch.cat([vv, va], 1), vb.num_heads, mask)
        xv = expert_post(vb, xv, mixed[:, :sv], cv, ctxv)
        xa = expert_post(ab, xa, mixed[:, sv:], ca_, ctxa)
    # video post: Head with per-token t, then unpatchify (kt, kh, kw, c) → [B, c, T, H, W]
    shift, scale = (ve.head.modulation.unsqueeze(0) + tv.unsqueeze(2)).chunk(2, dim=2)
    y = ve.head.head(ve.head.norm(xv) * (1 + scale.squeeze(2)) + shift.squeeze(2))
    pt, ph, pw = ve.patch_size
    c_out = y.shape[-1] // (pt * ph * pw)
    y = y.view(1, f, h, w, pt, ph, pw, c_out).permute(0, 7, 1, 4, 2, 5, 3, 6).reshape(1, c_out, f * pt, h * ph, w * pw)
    return y[0], ae.head(xa)[0]


def infer_action_first_frame(m, frame0, noise, text, proprio, steps, shift):
    """First-frame inference: MoT.prefill_video_cache on the clean frame 0 (t = 0), then Euler steps
    of the action expert alone against the cached K/V (MoT.forward_action_with_video_cache; every
    cached token is visible under the first-frame mask) on the Wan grid of
    WanFlowMatchScheduler.set_timesteps_wan: sigma = shift·u / (1 + (shift − 1)·u),
    u = linspace(1, 0, N + 1)[:-1], t = 1000·sigma, x += v·(sigma_next − sigma), sigma_N = 0."""
    ve, ae = m.mot.mixtures["video"], m.mot.mixtures["action"]
    ctx = context(m, text, proprio)
    xv, _, tmv, fv, ctxv, _ = video_pre(ve, frame0, 0.0, ctx)
    cache = []
    for vb in ve.blocks:
        cv = split_modulation(vb, tmv, True)
        q, k, v = expert_qkv(vb, xv, cv, fv)
        xv = expert_post(vb, xv, attention(q, k, v, vb.num_heads), cv, ctxv)
        cache.append((k, v))
    u = torch.linspace(1.0, 0.0, steps + 1, dtype=torch.float64)[:-1]
    sigmas = shift * u / (1 + (shift - 1) * u)
    x = noise.clone()
    for i in range(steps):
        sigma = sigmas[i]
        sigma_next = sigmas[i + 1] if i + 1 < steps else torch.zeros((), dtype=torch.float64)
        xa, tma, fa, ctxa = action_pre(ae, x, 1000.0 * float(sigma), ctx)
        for ab, (kc, vc) in zip(ae.blocks, cache):
            ca_ = split_modulation(ab, tma, False)
            qa, ka, va = expert_qkv(ab, xa, ca_, fa)
            xa = expert_post(ab, xa, attention(qa, torch.cat([kc, ka], 1), torch.cat([vc, va], 1), ab.num_heads),
                             ca_, ctxa)
        x = x + ae.head(xa) * (sigma_next - sigma)
    return x[0]


def main():
    mode = sys.argv[1]
    with open(sys.argv[2], "r", encoding="utf-8") as f:
        cfg = json.load(f)
    cfg = cfg.get("model", cfg)
    if mode == "make":
        inputs_path, payload_path, outputs_path = sys.argv[3:6]
        torch.manual_seed(7)
        m = WBWAMMiniature(cfg)
        with torch.no_grad():
            for p in m.parameters():  # every tensor random, away from the official inits
                p.copy_(0.4 * torch.randn_like(p))
        torch.save(m.payload(), payload_path)
        inp = read_safetensors(inputs_path)
        md = m.double()
        t_video, t_action = inp["t"].reshape(-1).tolist()
        frames, height, width = (int(v) for v in inp["grid"].reshape(-1).tolist())
        latents = inp["latents"].reshape(-1, frames, height, width)
        with torch.no_grad():
            v_video, v_action = joint_forward(md, latents.unsqueeze(0), inp["action"].unsqueeze(0),
                                              inp["text"].unsqueeze(0), inp["proprio"].reshape(1, -1), t_video,
                                              t_action, inp["mask"] > 0.5)
            steps, shift = int(inp["infer"].reshape(-1)[0]), float(inp["infer"].reshape(-1)[1])
            chunk = infer_action_first_frame(md, latents[:, :1].unsqueeze(0), inp["noise"].unsqueeze(0),
                                             inp["text"].unsqueeze(0), inp["proprio"].reshape(1, -1), steps, shift)
        write_safetensors(outputs_path, {"v_video": v_video, "v_action": v_action, "chunk": chunk})
    elif mode == "check":
        original = torch.load(sys.argv[3], map_location="cpu")
        exported = torch.load(sys.argv[4], map_location="cpu")
        fresh = WBWAMMiniature(cfg)
        fresh.mot.load_state_dict(exported["mot"], strict=True)  # WBWAM.load_checkpoint(strict=True)
        fresh.proprio_encoder.load_state_dict(exported["proprio_encoder"], strict=True)
        loaded = fresh.payload()
        bad = 0
        for part in ("mot", "proprio_encoder"):
            for key, ref in original[part].items():
                got = loaded[part][key]
                if got.dtype != ref.dtype or got.shape != ref.shape or not torch.equal(got, ref):
                    print(f"tensor {part}.{key} differs: {got.dtype} {tuple(got.shape)} vs {ref.dtype} {tuple(ref.shape)}")
                    bad += 1
        print(f"checked {sum(len(original[p]) for p in ('mot', 'proprio_encoder'))} tensors, {bad} differ")
        sys.exit(1 if bad else 0)
    else:
        sys.exit(f"unknown mode {mode}")


if __name__ == "__main__":
    main()
