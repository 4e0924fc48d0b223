#!/usr/bin/env python3
"""A vectorised NumPy implementation of the same GWR / Gamma-GWR algorithm.

It follows the operation order of the project's specification (the
`reference` and `paper` presets), vectorising each step's distance
computation and updates with NumPy. It is a reference point for speed
(`affcore gwr train` against it on the same data) and an independent check
of the golden figures:

    python3 benches/reference/gwr_numpy.py --data tests/data/gwr-blobs.csv --epochs 10
    # 95 neurons, 165 edges, qe_train 0.017139, qe 0.017057
    python3 benches/reference/gwr_numpy.py --perception-size   # timing run
    python3 benches/reference/gwr_numpy.py --perception-size --save-data blobs.csv

Needs only NumPy.
"""
import argparse
import json
import time

import numpy as np


class Gwr:
    def __init__(self, x0, x1, contexts=0, a_t=0.95, h_t=0.1, max_age=600,
                 preset="reference", tau_b=0.3, tau_n=0.1, kappa=1.05,
                 eps_b=0.2, eps_n=0.001, beta=0.7):
        self.rows = contexts + 1
        dim = len(x0)
        alphas = np.exp(-np.arange(self.rows, dtype=float))
        self.alphas = alphas / alphas.sum()
        self.W = np.zeros((64, self.rows, dim))
        self.W[0, 0], self.W[1, 0] = x0, x1
        self.h = np.ones(64)
        self.n = 2
        self.links = [{1: 0}, {0: 0}]  # neighbour -> stamp; age = clock - stamp
        self.clock = 0
        self.P = np.zeros((self.rows, dim))
        self.a_t, self.h_t, self.max_age = a_t, h_t, max_age
        self.marsland = preset == "paper"
        self.tau_b, self.tau_n, self.kappa = tau_b, tau_n, kappa
        self.eps_b, self.eps_n, self.beta = eps_b, eps_n, beta
        self.floor = 1.0 - 1.0 / kappa
        self.pending = False

    def habituate(self, i, tau):
        h = self.h[i] + tau * self.kappa * (1.0 - self.h[i]) - tau
        self.h[i] = max(h, self.floor)

    def connect(self, i, j):
        self.links[i][j] = self.clock
        self.links[j][i] = self.clock

    def disconnect(self, i, j):
        self.links[i].pop(j, None)
        self.links[j].pop(i, None)

    def step(self, x):
        n, W = self.n, self.W
        G = np.empty_like(self.P)
        G[0] = x
        G[1:] = self.beta * self.P[1:] + (1.0 - self.beta) * self.P[:-1]
        if self.rows == 1:
            d = np.sqrt(((W[:n, 0] - x) ** 2).sum(axis=1))
        else:
            diff = np.einsum("k,nkd->nd", self.alphas, W[:n] - G)
            d = np.sqrt((diff * diff).sum(axis=1))
        b = int(np.argmin(d))
        d_b = d[b]
        d[b] = np.inf
        s = int(np.argmin(d))
        self.P = W[b].copy()
        insert = np.exp(-d_b) < self.a_t and self.h[b] < self.h_t
        if self.marsland:
            if not insert:
                for j in self.links[b]:
                    self.links[b][j] -= 1
                    self.links[j][b] -= 1
        else:
            self.clock += 1
        if insert:
            if n == len(self.h):
                self.W = W = np.concatenate([W, np.zeros_like(W)])
                self.h = np.concatenate([self.h, np.ones_like(self.h)])
            W[n] = 0.5 * W[b] + 0.5 * G
            self.h[n] = 1.0
            self.links.append({})
            self.disconnect(b, s)
            self.connect(b, n)
            self.connect(s, n)
            self.n += 1
        else:
            self.connect(b, s)
            self.habituate(b, self.tau_b)
            W[b] += self.eps_b * self.h[b] * (G - W[b])
            nbrs = np.fromiter(self.links[b].keys(), dtype=int)
            W[nbrs] += (self.eps_n * self.h[nbrs])[:, None, None] * (G - W[nbrs])
            for j in nbrs:
                self.habituate(j, self.tau_n)
        if self.marsland:
            old = [j for j, st in self.links[b].items() if self.clock - st > self.max_age]
            for j in old:
                self.disconnect(b, j)
            if old or self.pending:
                self.remove_isolated()
        return d_b

    def prune_all(self):
        for i in range(self.n):
            for j in [j for j, st in self.links[i].items() if self.clock - st > self.max_age]:
                self.disconnect(i, j)

    def remove_isolated(self):
        keep = [i for i in range(self.n) if self.links[i]]
        if len(keep) == self.n:
            self.pending = False
            return
        if len(keep) < 2:
            self.pending = True
            return
        new = {old: k for k, old in enumerate(keep)}
        self.W[: len(keep)] = self.W[keep]
        self.h[: len(keep)] = self.h[keep]
        self.links = [{new[j]: st for j, st in self.links[i].items()} for i in keep]
        self.n = len(keep)
        self.pending = False

    def edges(self):
        return sum(len(l) for l in self.links) // 2


def train(data, epochs, preset, **params):
    net = Gwr(data[0], data[1], preset=preset, **params)
    for epoch in range(epochs):
        total = 0.0
        for x in data:
            total += net.step(x)
        if preset == "reference":
            net.prune_all()
    if preset == "reference":
        net.remove_isolated()
    weights = net.W[: net.n, 0]
    qe = np.mean([np.sqrt(((weights - x) ** 2).sum(axis=1)).min() for x in data])
    return net, total / len(data), qe


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data")
    ap.add_argument("--epochs", type=int, default=1)
    ap.add_argument("--preset", default="reference", choices=["reference", "paper"])
    ap.add_argument("--contexts", type=int, default=0)
    ap.add_argument("--activation-threshold", type=float)
    ap.add_argument("--habituation-threshold", type=float)
    ap.add_argument("--max-age", type=int)
    ap.add_argument("--perception-size", action="store_true",
                    help="20,000 x 200 samples in 150 Gaussian blobs, 50 epochs, preset paper")
    ap.add_argument("--save-data", help="write the samples as CSV (to train affcore on them)")
    a = ap.parse_args()
    if a.perception_size:
        rng = np.random.default_rng(3)
        centres = 0.2 + 0.6 * rng.random((150, 200))
        data = centres[np.arange(20000) % 150] + 0.04 * rng.standard_normal((20000, 200))
        a.epochs, a.preset = 50, "paper"
    else:
        data = np.loadtxt(a.data, delimiter=",", ndmin=2)
    if a.save_data:
        np.savetxt(a.save_data, data, delimiter=",", fmt="%.9g")
    defaults = {"reference": (0.95, 0.1, 600), "paper": (0.5, 0.2, 50)}[a.preset]
    params = dict(
        contexts=a.contexts,
        a_t=a.activation_threshold if a.activation_threshold is not None else defaults[0],
        h_t=a.habituation_threshold if a.habituation_threshold is not None else defaults[1],
        max_age=a.max_age if a.max_age is not None else defaults[2],
    )
    start = time.perf_counter()
    net, qe_train, qe = train(data, a.epochs, a.preset, **params)
    seconds = time.perf_counter() - start
    print(json.dumps({"neurons": net.n, "edges": net.edges(), "qe_train": qe_train,
                      "qe": qe, "seconds": round(seconds, 3)}))


if __name__ == "__main__":
    main()
