#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""wbwam against PyTorch from one run: alternating rounds of bench_mot and bench_mot_torch.py.

Usage: python3 benchmarks/torch/compare.py --bench build-bench/benchmarks/nn/bench_mot [--rounds 3]
       [--torch-python /usr/bin/python3] [--only training|denoise]

Per round and thread count (1, then 2): PyTorch's training step at batch 16, then wbwam's
(training_config::threads = the same count); then the 20-step cached denoise and prefill + denoise
(wbwam's are single-threaded; PyTorch's at the round's thread count). Each ratio is wbwam / PyTorch
within its round (the machine's speed drifts between rounds), on wall-clock medians; the 1-minute
load average before each round is printed with it. Needs no torch itself: it runs the PyTorch
script with --torch-python (Debian's /usr/bin/python3 has torch).
"""
import argparse
import json
import os
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def torch_times(py, threads, only, repeats):
    out = subprocess.run([py, os.path.join(HERE, "bench_mot_torch.py"), "--threads", str(threads), "--repeats",
                          str(repeats), "--only", only], check=True, capture_output=True, text=True).stdout
    res = {}
    for m in re.finditer(r"^(\w+)_ms ([0-9.]+) \(cpu ([0-9.]+)\)", out, re.M):
        res[m.group(1)] = (float(m.group(2)), float(m.group(3)))
    return res


def wbwam_times(bench, flt, repeats):
    out = subprocess.run([bench, "--benchmark_filter=" + flt, "--benchmark_repetitions=" + str(repeats),
                          "--benchmark_report_aggregates_only=true", "--benchmark_format=json"], check=True,
                         capture_output=True, text=True).stdout
    res = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("aggregate_name") != "median":
            continue
        scale = {"ms": 1.0, "us": 1e-3, "ns": 1e-6, "s": 1e3}[b["time_unit"]]
        res[b["run_name"]] = (b["real_time"] * scale, b["cpu_time"] * scale)
    return res


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bench", required=True, help="the bench_mot binary")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--torch-python", default="/usr/bin/python3")
    ap.add_argument("--only", default="", help="training or denoise (default both)")
    ap.add_argument("--threads", default="1,2")
    args = ap.parse_args()
    threads = [int(t) for t in args.threads.split(",")]
    rows = []  # (measure, threads, round, load, wbwam wall, torch wall)
    for r in range(args.rounds):
        for n in threads:
            if args.only in ("", "training"):
                load = os.getloadavg()[0]
                t = torch_times(args.torch_python, n, "training", 3)["training_step_batch16"]
                w = wbwam_times(args.bench, f"training_step_batch16/threads:{n}/", 3)
                w = next(iter(w.values()))
                rows.append(("training step, batch 16", n, r, load, w[0], t[0]))
                print(f"round {r} threads {n} load {load:.1f}: training wbwam {w[0]:.1f} ms, torch {t[0]:.1f} ms,"
                      f" ratio {w[0] / t[0]:.3f}", flush=True)
            if args.only in ("", "denoise"):
                load = os.getloadavg()[0]
                t = torch_times(args.torch_python, n, "denoise", 5)
                w = wbwam_times(args.bench, "denoise20", 5)
                for key, name in (("denoise20_cached", "BM_mot_denoise20_cached"),
                                  ("prefill_and_denoise20", "BM_mot_prefill_and_denoise20")):
                    rows.append((key.replace("_", " "), n, r, load, w[name][0], t[key][0]))
                    print(f"round {r} threads {n} load {load:.1f}: {key} wbwam {w[name][0]:.2f} ms, torch "
                          f"{t[key][0]:.2f} ms, ratio {w[name][0] / t[key][0]:.3f}", flush=True)
    print("\n| measure | PyTorch threads | wbwam ms | PyTorch ms | ratio per round | load (1 min) |")
    print("|---|---|---|---|---|---|")
    for measure in dict.fromkeys(x[0] for x in rows):
        for n in threads:
            sel = [x for x in rows if x[0] == measure and x[1] == n]
            if not sel:
                continue
            print(f"| {measure} | {n} | " + " / ".join(f"{x[4]:.1f}" for x in sel) + " | " +
                  " / ".join(f"{x[5]:.1f}" for x in sel) + " | " + " / ".join(f"{x[4] / x[5]:.3f}" for x in sel) +
                  " | " + " / ".join(f"{x[3]:.1f}" for x in sel) + " |")
    tr = {n: [x for x in rows if x[0].startswith("training") and x[1] == n] for n in threads}
    if 1 in tr and 2 in tr and tr[1] and tr[2]:
        print("\nwbwam 1-thread / 2-thread training step per round: " +
              " / ".join(f"{a[4] / b[4]:.2f}" for a, b in zip(tr[1], tr[2])))
    return 0


if __name__ == "__main__":
    sys.exit(main())
