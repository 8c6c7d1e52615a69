"""All queries of the 256 street maps through HEVC (β = γ = λ = 0): how many are longer
than the octile optimum, and the mean length ratio against Theta* on every 10th query.
Run: .venv/bin/python benches/hevc_street256_sweep.py"""

import time

import numpy as np

import hevc_otpa as ho
from hevc_otpa import maps

n = 0
longer = []
ratios_theta = []
t0 = time.time()
W = ho.Weights.length_only()
for path in maps.street_maps(256):
    g = ho.OccupancyGrid.from_movingai(path)
    sc = maps.load_scen(path.with_name(path.name + ".scen"))
    st = np.array([[q.start[0] + 0.5, q.start[1] + 0.5] for q in sc])
    go = np.array([[q.goal[0] + 0.5, q.goal[1] + 0.5] for q in sc])
    res = g._core.plan_many("hevc", st, go, 0.0, None, 30.0, W.as_tuple())
    th = g._core.plan_many("theta*", st[::10], go[::10], 0.0)
    for q, r in zip(sc, res, strict=True):
        n += 1
        if isinstance(r, BaseException):
            longer.append((path.stem, q, repr(r)))
            continue
        L = np.linalg.norm(np.diff(r[0], axis=0), axis=1).sum()
        if L > q.optimal + 1e-6:
            longer.append((path.stem, q, L))
    for j, r in enumerate(th):
        L = np.linalg.norm(np.diff(r[0], axis=0), axis=1).sum()
        Lh = np.linalg.norm(np.diff(res[10 * j][0], axis=0), axis=1).sum()
        ratios_theta.append(Lh / L if L > 0 else 1.0)
print(
    "queries",
    n,
    "longer than optimum",
    len(longer),
    "rate",
    1 - len(longer) / n,
    "time",
    time.time() - t0,
)
print(
    "mean HEVC(length-only)/Theta* on every 10th query:", np.mean(ratios_theta), len(ratios_theta)
)
for x in longer[:20]:
    print(x)
