#!/usr/bin/python3
# SPDX-License-Identifier: BSD-3-Clause
"""Convert an official WB-WAM checkpoint (.pt) to the flat safetensors file wbwam imports, and back.

  pt_to_safetensors.py STEP.pt OUT.safetensors [--config config.yaml]
  pt_to_safetensors.py --reverse IN.safetensors OUT.pt

The official `WBWAM.save_checkpoint` (training/src/wbwam/models/wan22/wbwam.py) writes the payload
{"mot": MoT.state_dict(), "proprio_encoder": Linear.state_dict(), "step": int, "torch_dtype": str};
forward, its tensors are written as "mot.<key>" and "proprio_encoder.<key>" (dtype kept: BF16, F16,
F32 or F64), "step" and "torch_dtype" go to __metadata__, and with --config the `model` section of
the resolved training config (YAML or JSON) is stored as JSON under "wbwam.official.model_config".
--reverse rebuilds that payload (F32 tensors as stored) for `WBWAM.load_checkpoint`.
The safetensors format is written by hand (8-byte little-endian header length, JSON header, raw
little-endian data); only torch, numpy and (for a YAML --config) PyYAML are needed, as shipped
by Debian's python3-torch / python3-yaml.
"""
import argparse
import json
import struct
import sys

import numpy as np
import torch

CONFIG_KEY = "wbwam.official.model_config"
TO_NAME = {torch.float32: "F32", torch.float64: "F64", torch.float16: "F16", torch.bfloat16: "BF16"}
FROM_NAME = {"F32": torch.float32, "F64": torch.float64, "F16": torch.float16, "BF16": torch.bfloat16}


def tensor_bytes(t):
    t = t.detach().cpu().contiguous()
    if t.dtype == torch.bfloat16:
        return t.view(torch.int16).numpy().astype("<i2").tobytes()
    return t.numpy().astype(t.numpy().dtype.newbyteorder("<")).tobytes()


def write_safetensors(path, tensors, metadata):
    header, blobs, offset = {}, [], 0
    if metadata:
        header["__metadata__"] = metadata
    for name, t in tensors.items():
        if t.dtype not in TO_NAME:
            sys.exit(f"pt_to_safetensors: tensor '{name}' has dtype {t.dtype}, expected float32/64/16 or bfloat16")
        b = tensor_bytes(t)
        header[name] = {"dtype": TO_NAME[t.dtype], "shape": list(t.shape), "data_offsets": [offset, offset + len(b)]}
        blobs.append(b)
        offset += len(b)
    h = json.dumps(header).encode("utf-8")
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)


def read_safetensors(path):
    with open(path, "rb") as f:
        raw = f.read()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8:8 + n].decode("utf-8"))
    data = raw[8 + n:]
    meta = header.pop("__metadata__", {})
    out = {}
    for name, info in header.items():
        begin, end = info["data_offsets"]
        dt = FROM_NAME[info["dtype"]]
        buf = bytearray(data[begin:end])
        if dt == torch.bfloat16:
            t = torch.frombuffer(buf, dtype=torch.int16).view(torch.bfloat16)
        else:
            t = torch.frombuffer(buf, dtype=dt)
        out[name] = t.reshape(info["shape"]).clone()
    return out, meta


def load_config(path):
    with open(path, "r", encoding="utf-8") as f:
        text = f.read()
    try:
        cfg = json.loads(text)
    except json.JSONDecodeError:
        import yaml
        cfg = yaml.safe_load(text)
    return cfg.get("model", cfg)


def forward(args):
    payload = torch.load(args.input, map_location="cpu")
    if not isinstance(payload, dict) or "mot" not in payload:
        sys.exit(f"pt_to_safetensors: '{args.input}' is not a WBWAM.save_checkpoint payload (no 'mot' key)")
    tensors = {f"mot.{k}": v for k, v in payload["mot"].items()}
    if payload.get("proprio_encoder") is not None:
        tensors.update({f"proprio_encoder.{k}": v for k, v in payload["proprio_encoder"].items()})
    meta = {}
    for key in ("step", "torch_dtype"):
        if payload.get(key) is not None:
            meta[key] = str(payload[key])
    if args.config:
        meta[CONFIG_KEY] = json.dumps(load_config(args.config))
    write_safetensors(args.output, tensors, meta)


def reverse(args):
    tensors, meta = read_safetensors(args.input)
    payload = {"mot": {}, "proprio_encoder": {}, "step": None, "torch_dtype": meta.get("torch_dtype", "torch.float32")}
    if "step" in meta:
        payload["step"] = int(meta["step"])
    for name, t in tensors.items():
        if name.startswith("mot."):
            payload["mot"][name[4:]] = t
        elif name.startswith("proprio_encoder."):
            payload["proprio_encoder"][name[len("proprio_encoder."):]] = t
        else:
            sys.exit(f"pt_to_safetensors: tensor '{name}' is neither mot.* nor proprio_encoder.*")
    torch.save(payload, args.output)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("input")
    p.add_argument("output")
    p.add_argument("--config", help="the run's resolved config.yaml (or JSON); stored as the model config")
    p.add_argument("--reverse", action="store_true", help="safetensors -> .pt payload")
    args = p.parse_args()
    reverse(args) if args.reverse else forward(args)


if __name__ == "__main__":
    main()
