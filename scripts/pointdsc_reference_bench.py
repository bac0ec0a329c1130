#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Reference-style dense PointDSC inference in PyTorch, timed next to gmf's C++ port.

This is gmf's own code, written from docs/paper.md §4 in the reference's dense form: every
N×N quantity is materialised as the original does it (β from the norms of all pairwise
differences, the 12 attention layers as einsum → softmax → einsum over N×N, the NMS relation,
the full N×N feature distance matrix for the seeds' kNN, the [S, N, 3] hypothesis residuals).
It loads the parity fixture's weights (a plain dict with the reference's key names), so its
output can be compared with the port's (`gmf_torch_bench --compare`).

  /usr/bin/python3 scripts/pointdsc_reference_bench.py --sizes 1000 5000 --repeat 3
      one process per N (peak RSS = ru_maxrss of that process), a JSON line per N with --json
  ... --train-step                 also forward + BCE backward + Adam, batch 16 × N 1000
  ... --write-inputs DIR           the fixture's input recipe at each N -> DIR/case_n<N>.pt
  ... --save CASE.pt --sizes N     inputs and outputs of one run, for gmf_torch_bench --compare

Needs Debian's python3-torch (/usr/bin/python3). Run it under the allocator settings the timing
should see, e.g. MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=68719476736 (glibc keeps freed
memory instead of returning it to the kernel; the as-installed default is ~10x slower at N=5000).
"""
import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import time

import numpy as np
import torch
from torch import nn

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIXTURE = os.path.join(ROOT, "..", "shared", "data", "reference", "pointdsc_3dmatch")


# ---------------------------------------------------------------------------------------------
# Network (module names = the reference checkpoint's keys).

def conv(cin, cout):
    return nn.Conv1d(cin, cout, kernel_size=1)


class NonLocalBlock(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.fc_message = nn.Sequential(conv(c, c // 2), nn.BatchNorm1d(c // 2), nn.ReLU(),
                                        conv(c // 2, c // 2), nn.BatchNorm1d(c // 2), nn.ReLU(),
                                        conv(c // 2, c))
        self.projection_q = conv(c, c)
        self.projection_k = conv(c, c)
        self.projection_v = conv(c, c)

    def forward(self, feat, beta):
        b, c, n = feat.shape
        q = self.projection_q(feat).view(b, 1, c, n)
        k = self.projection_k(feat).view(b, 1, c, n)
        v = self.projection_v(feat).view(b, 1, c, n)
        logits = torch.einsum("bhco,bhci->bhoi", q, k) / math.sqrt(c)  # [B, 1, N, N]
        weight = torch.softmax(beta[:, None] * logits, dim=-1)
        message = torch.einsum("bhoi,bhci->bhco", weight, v).reshape(b, -1, n)
        return feat + self.fc_message(message)


class NonLocalNet(nn.Module):
    def __init__(self, in_dim, num_layers, c):
        super().__init__()
        self.blocks = nn.ModuleDict()
        self.layer0 = conv(in_dim, c)
        self.num_layers = num_layers
        for i in range(num_layers):
            self.blocks[f"PointCN_layer_{i}"] = nn.Sequential(conv(c, c), nn.BatchNorm1d(c),
                                                              nn.ReLU())
            self.blocks[f"NonLocal_layer_{i}"] = NonLocalBlock(c)

    def forward(self, corr, beta):
        feat = self.layer0(corr)
        for i in range(self.num_layers):
            feat = self.blocks[f"PointCN_layer_{i}"](feat)
            feat = self.blocks[f"NonLocal_layer_{i}"](feat, beta)
        return feat


def pairwise_distance(x):  # [B, N, 3] -> [B, N, N], as the reference: norm of the differences
    return torch.norm(x[:, :, None, :] - x[:, None, :, :], dim=-1)


class PointDSC(nn.Module):
    def __init__(self, in_dim=6, num_layers=12, c=128, sigma_d=0.10):
        super().__init__()
        self.sigma = nn.Parameter(torch.tensor([1.0]))
        self.sigma_spat = nn.Parameter(torch.tensor([sigma_d]), requires_grad=False)
        self.encoder = NonLocalNet(in_dim, num_layers, c)
        self.classification = nn.Sequential(conv(c, 32), nn.ReLU(), conv(32, 32), nn.ReLU(),
                                            conv(32, 1))
        # Solver settings (3DMatch, spec §4).
        self.inlier_threshold = 0.10
        self.nms_radius = 0.10
        self.ratio = 0.1
        self.k = 40
        self.num_iterations = 10

    def network(self, corr, src, tgt):
        with torch.no_grad():
            src_dist = pairwise_distance(src)
            beta = torch.clamp(1.0 - (src_dist - pairwise_distance(tgt)) ** 2 /
                               self.sigma_spat ** 2, min=0)
        feat = self.encoder(corr.permute(0, 2, 1), beta)
        logits = self.classification(feat).squeeze(1)
        normed = nn.functional.normalize(feat, p=2, dim=1).permute(0, 2, 1)
        return src_dist, feat, logits, normed

    def forward(self, corr, src, tgt):
        src_dist, feat, logits, normed = self.network(corr, src, tgt)
        out = [solve(self, logits[b], normed[b], src[b], tgt[b], src_dist[b])
               for b in range(src.shape[0])]
        return feat, logits, out


# ---------------------------------------------------------------------------------------------
# Test-time solver, dense.

def weighted_procrustes(a, b, w):  # a, b [S, n, 3], w [S, n] -> T [S, 4, 4]
    w = torch.clamp(w, min=0)
    denom = w.sum(1, keepdim=True)[:, :, None] + 1e-6
    ca = (a * w[:, :, None]).sum(1, keepdim=True) / denom
    cb = (b * w[:, :, None]).sum(1, keepdim=True) / denom
    H = (a - ca).transpose(1, 2) @ torch.diag_embed(w) @ (b - cb)
    U, _, V = torch.svd(H)
    Ut = U.transpose(1, 2)
    D = torch.eye(3).repeat(a.shape[0], 1, 1)
    D[:, 2, 2] = torch.det(V @ Ut)
    R = V @ D @ Ut
    t = cb.transpose(1, 2) - R @ ca.transpose(1, 2)
    T = torch.eye(4).repeat(a.shape[0], 1, 1)
    T[:, :3, :3] = R
    T[:, :3, 3:] = t
    return T


def residuals(T, src, tgt):  # T [S, 4, 4] -> [S, N]
    pred = (torch.einsum("snm,mk->snk", T[:, :3, :3], src.T) + T[:, :3, 3:]).permute(0, 2, 1)
    return torch.norm(pred - tgt[None], dim=-1)


def solve(m, logits, normed, src, tgt, src_dist):
    n = logits.shape[0]
    relation = (logits[:, None] >= logits[None, :]) | (src_dist >= m.nms_radius)
    is_local_max = relation.all(-1).float()
    seeds = torch.argsort(logits * is_local_max, descending=True)[:int(n * m.ratio)]
    k = min(m.k, n - 1)
    feature_dist = 2 - 2 * normed @ normed.T  # [N, N], as the reference
    knn = torch.topk(feature_dist[seeds], k + 1, dim=-1, largest=False)[1][:, 1:]
    s = seeds.shape[0]
    f = normed[knn.reshape(-1)].view(s, k, -1)
    feature_M = torch.clamp(1 - (1 - f @ f.transpose(1, 2)) / m.sigma ** 2, min=0)

    def local_dist(p):
        q = p[knn.reshape(-1)].view(s, k, 3)
        return ((q[:, :, None] - q[:, None]) ** 2).sum(-1) ** 0.5

    spatial_M = torch.clamp(1 - (local_dist(src) - local_dist(tgt)) ** 2 / m.sigma_spat ** 2,
                            min=0)
    M = feature_M * spatial_M
    M.diagonal(dim1=1, dim2=2).zero_()
    v = torch.ones_like(M[:, :, :1])
    last = v
    for _ in range(m.num_iterations):
        v = torch.bmm(M, v)
        v = v / (torch.norm(v, dim=1, keepdim=True) + 1e-6)
        if torch.allclose(v, last):
            break
        last = v
    eig = v.squeeze(-1)
    weights = eig / (eig.sum(-1, keepdim=True) + 1e-6)
    seed_T = weighted_procrustes(src[knn.reshape(-1)].view(s, k, 3),
                                 tgt[knn.reshape(-1)].view(s, k, 3), weights)
    dist = residuals(seed_T, src, tgt)
    fitness = (dist < m.inlier_threshold).float().mean(-1)
    best = int(fitness.argmax())
    labels = dist[best] < m.inlier_threshold
    T = seed_T[best]
    previous = 0
    for _ in range(20):  # post-refinement
        d = residuals(T[None], src, tgt)[0]
        inl = d < m.inlier_threshold
        if int(inl.sum()) == previous:
            break
        previous = int(inl.sum())
        w = 1 / (1 + (d / m.inlier_threshold) ** 2)
        T = weighted_procrustes(src[inl][None], tgt[inl][None], w[inl][None])[0]
    return {"seeds": seeds, "labels": labels, "final_trans": T}


# ---------------------------------------------------------------------------------------------
# Inputs: the parity fixture's recipe (its README) at N correspondences.

def euler(a):
    cx, sx, cy, sy, cz, sz = (math.cos(a[0]), math.sin(a[0]), math.cos(a[1]), math.sin(a[1]),
                              math.cos(a[2]), math.sin(a[2]))
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rx @ ry @ rz


def recipe_case(n):
    rng = np.random.default_rng(0)
    R = euler(rng.uniform(0, 2 * np.pi, 3))
    t = rng.uniform(-1, 1, 3)
    src = rng.uniform(0, 3, (n, 3))
    perm = rng.permutation(n)
    ni = n // 10
    inliers, outliers = np.sort(perm[:ni]), np.sort(perm[ni:])
    noise = rng.normal(0, 0.01, (ni, 3))
    out = rng.uniform(0, 3, (n - ni, 3))
    tgt = src @ R.T + t
    tgt[inliers] += noise
    tgt[outliers] = out @ R.T + t
    src, tgt = src.astype(np.float32), tgt.astype(np.float32)
    corr = np.concatenate([src, tgt], axis=1)
    corr = corr - corr.mean(axis=0)
    labels = np.zeros(n, dtype=np.float32)
    labels[inliers] = 1
    return {"src_keypts": torch.from_numpy(src)[None], "tgt_keypts": torch.from_numpy(tgt)[None],
            "corr_pos": torch.from_numpy(corr)[None], "gt_labels": torch.from_numpy(labels)[None]}


def load_model(weights):
    model = PointDSC()
    if weights and os.path.exists(weights):
        model.load_state_dict(torch.load(weights, map_location="cpu"), strict=True)
    return model.eval()


def peak_rss_mib():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


# ---------------------------------------------------------------------------------------------

def child(args):
    """Times one configuration in this process; prints one JSON line."""
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    model = load_model(args.weights)
    row = {"threads": args.threads, "torch": torch.__version__}
    if args.child_train:
        batch, n = 16, 1000
        cases = [recipe_case(n) for _ in range(1)]
        g = torch.Generator().manual_seed(1)
        idx = [torch.randperm(n, generator=g) for _ in range(batch)]
        c = cases[0]
        src = torch.cat([c["src_keypts"][:, i] for i in idx])
        tgt = torch.cat([c["tgt_keypts"][:, i] for i in idx])
        corr = torch.cat([c["corr_pos"][:, i] for i in idx])
        labels = torch.cat([c["gt_labels"][:, i] for i in idx])
        model.train()
        adam = torch.optim.Adam(model.parameters(), lr=1e-4)

        def run():
            adam.zero_grad()
            _, _, logits, _ = model.network(corr, src, tgt)
            loss = nn.functional.binary_cross_entropy_with_logits(logits, labels)
            loss.backward()
            adam.step()
        row.update({"config": "train_step", "batch": batch, "n": n})
    else:
        n = args.child
        c = recipe_case(n)

        def run():
            with torch.no_grad():
                model(c["corr_pos"], c["src_keypts"], c["tgt_keypts"])
        row.update({"config": "infer", "n": n})
    for _ in range(args.warmup):
        run()
    times, cpu = [], []
    for _ in range(args.repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        run()
        times.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.process_time() - c0) * 1e3)
    # cpu_ms: process CPU time (all threads) of the median run; on a loaded machine it is the
    # steadier measure of the work done.
    row.update({"median_ms": statistics.median(times), "min_ms": min(times), "runs": len(times),
                "cpu_ms": statistics.median(cpu), "peak_rss_MiB": peak_rss_mib()})
    print(json.dumps(row), flush=True)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--sizes", type=int, nargs="+", default=[1000, 5000])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--warmup", type=int, default=1)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--weights", default=os.path.join(FIXTURE, "weights.pt"))
    p.add_argument("--train-step", action="store_true")
    p.add_argument("--json", action="store_true")
    p.add_argument("--write-inputs", metavar="DIR")
    p.add_argument("--save", metavar="CASE.pt")
    p.add_argument("--child", type=int, help=argparse.SUPPRESS)
    p.add_argument("--child-train", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args()

    if args.child is not None or args.child_train:
        return child(args)
    if args.write_inputs:
        os.makedirs(args.write_inputs, exist_ok=True)
        for n in args.sizes:
            torch.save(recipe_case(n), os.path.join(args.write_inputs, f"case_n{n}.pt"))
        return
    if args.save:
        torch.set_num_threads(args.threads)
        n = args.sizes[0]
        c = recipe_case(n)
        with torch.no_grad():
            feat, logits, out = load_model(args.weights)(c["corr_pos"], c["src_keypts"],
                                                         c["tgt_keypts"])
        c.update({"corr_features": feat, "confidence_logits": logits,
                  "seeds": out[0]["seeds"], "final_labels": out[0]["labels"][None],
                  "final_trans": out[0]["final_trans"][None]})
        torch.save(c, args.save)
        return

    rows = []
    base = [sys.executable, os.path.abspath(__file__), "--repeat", str(args.repeat), "--warmup",
            str(args.warmup), "--threads", str(args.threads), "--weights", args.weights]
    configs = [["--child", str(n)] for n in args.sizes]
    if args.train_step:
        configs.append(["--child-train"])
    for extra in configs:
        r = subprocess.run(base + extra, capture_output=True, text=True)
        if r.returncode != 0:
            print(r.stderr, file=sys.stderr)
            rows.append({"config": " ".join(extra), "error": r.returncode})
            continue
        rows.append(json.loads(r.stdout.strip().splitlines()[-1]))
    if args.json:
        for row in rows:
            print(json.dumps(row))
        return
    print("| config | N | median ms | min ms | cpu ms | runs | peak RSS MiB |")
    print("|---|---|---|---|---|---|---|")
    for row in rows:
        if "error" in row:
            print(f"| {row['config']} | failed ({row['error']}) | | | | | |")
            continue
        print(f"| {row['config']} | {row['n']} | {row['median_ms']:.1f} | {row['min_ms']:.1f} | "
              f"{row['cpu_ms']:.1f} | {row['runs']} | {row['peak_rss_MiB']:.0f} |")


if __name__ == "__main__":
    main()
