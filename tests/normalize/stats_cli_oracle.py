# SPDX-License-Identifier: BSD-3-Clause
"""Oracle for `wbwam stats`: random [N, T, D] windows with random masks (some (t, d) never valid),
quantiles computed with numpy the way the WB-WAM reference's `wb_stats.py` `_masked_stats_2d` does
(np.partition(v, k)[k] with k = max(0, min(int(q * (n - 1)), n - 1)); zero where no entry is valid),
compared exactly with the CLI's output. Runs offline: python3 stats_cli_oracle.py /path/to/wbwam TMPDIR"""
import json
import os
import subprocess
import sys

import numpy as np


def reference(x, valid, q):
    n_, t_, d_ = x.shape
    out = np.zeros((t_, d_))
    for t in range(t_):
        for d in range(d_):
            v = x[valid[:, t, d], t, d]
            if v.size == 0:
                continue
            k = max(0, min(int(q * (v.size - 1)), v.size - 1))
            out[t, d] = np.partition(v, k)[k]
    return out


def main():
    cli, tmp = sys.argv[1], sys.argv[2]
    rng = np.random.default_rng(20261217)
    for case, (n, t, d) in enumerate([(1, 1, 1), (5, 4, 3), (101, 6, 5), (1000, 3, 7)]):
        x = np.round(rng.normal(size=(n, t, d)) * 3.0, 3)
        valid = rng.random((n, t, d)) > 0.3
        valid[:, 0, 0] = False if n > 1 else valid[:, 0, 0]  # one (t, d) without a valid entry
        path = os.path.join(tmp, f"wbwam_stats_oracle_{case}.json")
        mask = valid.astype(int).tolist() if case % 2 else valid.tolist()  # 0/1 and booleans
        with open(path, "w") as f:
            json.dump({"windows": x.tolist(), "mask": mask}, f)
        for qs in ([0.01, 0.99], [0.001, 0.999, 0.5]):
            out = subprocess.run([cli, "stats", "--input", path, "--quantiles", ",".join(map(str, qs))],
                                 check=True, capture_output=True, text=True).stdout
            got = json.loads(out)
            for q in qs:
                key = "q" + f"{q:.12f}".rstrip("0").split(".")[1]
                want = reference(x, valid, q)
                if not np.array_equal(np.array(got[key]), want):
                    print(f"case {case} q {q}: CLI {got[key]} != numpy {want.tolist()}")
                    return 1
    print("wbwam stats matches the numpy reference")
    return 0


if __name__ == "__main__":
    sys.exit(main())
