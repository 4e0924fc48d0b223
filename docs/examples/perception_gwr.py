#!/usr/bin/env python3
"""A Perception-GWR from Python, step by step: fit a network of the paper's
Perception-GWR on fused features, label its neurons with arousal-valence,
read held-out people's affect through it, and plot its neurons.

    pip install ./python matplotlib
    python docs/examples/perception_gwr.py --out perception-gwr.png

The features are the engine's stand-in for the MCCNN's 200-d fused
features (affcore.synthetic_features); features exported by ``affcore mccnn``
work the same way (np.loadtxt them).
"""
import argparse
import time

import numpy as np

import affcore

ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
ap.add_argument("--samples", type=int, default=20000)
ap.add_argument("--epochs", type=int, default=5)
ap.add_argument("--out", default="perception-gwr.png")
args = ap.parse_args()

# 1. Features of 24 people expressing arousal-valence drawn from [-1, 1]^2.
X, y = affcore.synthetic_features(args.samples, persons=24, seed=1)

# 2. The paper's Perception-GWR (h_T 0.2, a_T 0.5, max age 50, the paper's
#    options) in the precision the engine's sessions use.
start = time.perf_counter()
gwr = affcore.GWR(base="perception-gwr", epochs=args.epochs, precision="f32").fit(X)
took = time.perf_counter() - start
print(f"{gwr.n_neurons_} neurons, {len(gwr.edges_)} edges after {args.epochs} epochs "
      f"on {len(X)} x {X.shape[1]} features in {took:.1f} s; qe {gwr.qe_:.4f}")

# 3. Each neuron's label: the mean arousal-valence of the rows it wins.
gwr.label(X, y)

# 4. Eight people the network has never seen, read through their BMUs.
X_new, y_new = affcore.synthetic_features(2000, persons=8, first_person=24, seed=2)
read = gwr.labels_[gwr.predict(X_new)]
error = np.abs(read - y_new).mean(axis=0)
corr = [np.corrcoef(read[:, i], y_new[:, i])[0, 1] for i in range(2)]
print(f"held-out people: mean absolute error arousal {error[0]:.3f}, valence {error[1]:.3f}; "
      f"correlation {corr[0]:.3f}, {corr[1]:.3f}")

# 5. The neurons: where their labels lie in arousal-valence space (with the
#    network's edges), and their weights' first two principal components.
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

labels, edges = gwr.labels_, gwr.edges_
fig, (left, right) = plt.subplots(1, 2, figsize=(11, 5))
for a, b, _age in edges:
    left.plot(labels[[a, b], 1], labels[[a, b], 0], color="0.85", lw=0.5, zorder=1)
left.scatter(labels[:, 1], labels[:, 0], s=14, c="C0", zorder=2)
left.set(xlabel="valence", ylabel="arousal", title="Neurons by label, with their edges",
         xlim=(-1.1, 1.1), ylim=(-1.1, 1.1))
weights = gwr.weights_ - gwr.weights_.mean(axis=0)
_, _, axes = np.linalg.svd(weights, full_matrices=False)
pcs = weights @ axes[:2].T
points = right.scatter(pcs[:, 0], pcs[:, 1], c=labels[:, 1], cmap="coolwarm", s=10)
fig.colorbar(points, ax=right, label="valence")
right.set(xlabel="PC 1", ylabel="PC 2", title="Neuron weights, first two components")
fig.suptitle(f"Perception-GWR: {gwr.n_neurons_} neurons on {X.shape[1]}-d fused features")
fig.tight_layout()
fig.savefig(args.out, dpi=120)
print(f"figure in {args.out}")
