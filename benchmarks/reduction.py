"""``reduction``: contacts/s of the stress and the four anisotropies, vectorized against per-contact Python
loops on synthetic contacts, with peak memory."""

from __future__ import annotations

import time

import numpy as np
import pandas as pd


def _synthetic_contacts(n: int, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    theta = rng.uniform(0, 2 * np.pi, n)
    nx, ny = np.cos(theta), np.sin(theta)
    ln = 0.1 * (1 + 0.1 * np.cos(2 * theta)) * rng.uniform(0.8, 1.2, n)
    fn = 100 * (1 + 0.4 * np.cos(2 * theta)) * rng.exponential(1.0, n)
    ft = 20 * np.sin(2 * theta) * rng.uniform(0, 1, n)
    return pd.DataFrame(
        {
            "id1": np.arange(n) + 4,
            "id2": np.arange(n) + 5,
            "nx": nx,
            "ny": ny,
            "lx": ln * nx,
            "ly": ln * ny,
            "fx": fn * nx - ft * ny,
            "fy": fn * ny + ft * nx,
            "fn": fn,
            "ft": ft,
            "wall": 0,
        }
    )


def _rows_tolist(c: pd.DataFrame):
    """Contacts as tuples from plain Python lists (the fastest pure-Python iteration)."""
    return zip(*(c[k].tolist() for k in ("nx", "ny", "lx", "ly", "fx", "fy", "fn", "ft")))


def _rows_itertuples(c: pd.DataFrame):
    """Contacts as DataFrame rows (the straightforward way to loop over a table)."""
    for row in c.itertuples(index=False):
        yield row.nx, row.ny, row.lx, row.ly, row.fx, row.fy, row.fn, row.ft


def _loop_reduction(c: pd.DataFrame, rows=_rows_tolist, n_bins: int = 36) -> dict:
    """The same numbers as the vectorized reduction, one contact at a time in plain Python."""
    import math

    sxx = syy = sxy = 0.0
    counts = [0] * n_bins
    sums = {k: [0.0] * n_bins for k in ("ln", "fn", "ft")}
    for nx, ny, lx, ly, fx, fy, fn, ft in rows(c):
        sxx += fx * lx
        syy += fy * ly
        sxy += 0.5 * (fx * ly + fy * lx)
        if ny < 0 or (ny == 0 and nx < 0):
            nx, ny = -nx, -ny
        theta = math.atan2(ny, nx) % math.pi
        k = min(int(theta / math.pi * n_bins), n_bins - 1)
        counts[k] += 1
        sums["ln"][k] += abs(lx * nx + ly * ny)
        sums["fn"][k] += fn
        sums["ft"][k] += -ft
    centres = [(k + 0.5) * math.pi / n_bins for k in range(n_bins)]
    out = {"sigma": (sxx, syy, sxy)}

    def harmonic(values, weights):
        # 3x3 normal equations of values ~ c0 + c1 cos 2t + c2 sin 2t, solved by hand (Cramer).
        basis = [(1.0, math.cos(2 * t), math.sin(2 * t)) for t in centres]
        a = [[sum(w * b[i] * b[j] for b, w in zip(basis, weights)) for j in range(3)] for i in range(3)]
        r = [sum(w * b[i] * v for b, w, v in zip(basis, weights, values)) for i in range(3)]

        def det(m):
            return (
                m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
            )

        d = det(a)
        return [det([[r[i] if j == col else a[i][j] for j in range(3)] for i in range(3)]) / d for col in range(3)]

    total = sum(counts)
    c0, c1, c2 = harmonic([n / total / (math.pi / n_bins) for n in counts], [1.0] * n_bins)
    out["a_c"] = math.hypot(c1, c2) / c0
    for key in ("ln", "fn"):
        c0, c1, c2 = harmonic([s / n for s, n in zip(sums[key], counts)], counts)
        out["a_" + key] = math.hypot(c1, c2) / c0
        if key == "fn":
            mean_fn = c0
    _, d1, d2 = harmonic([s / n for s, n in zip(sums["ft"], counts)], counts)
    out["a_ft"] = math.hypot(d1, d2) / mean_fn
    return out


def reduction(n_contacts: int = 100_000) -> dict[str, pd.DataFrame]:
    """Contacts/s of stress + the four anisotropies: vectorized against a per-contact Python loop; peak memory."""
    import tracemalloc

    from granscalp import fabric, reduce

    contacts = _synthetic_contacts(n_contacts)

    def vectorized():
        sigma = reduce.stress_tensor(contacts[["fx", "fy"]].to_numpy(), contacts[["lx", "ly"]].to_numpy(), 1.0)
        return sigma, fabric.anisotropies_fit(contacts), None

    def best_of(function, repeats):
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            result = function()
            times.append(time.perf_counter() - t0)
        return min(times), result

    tracemalloc.start()
    vectorized()
    peak_vectorized = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    tracemalloc.start()
    _loop_reduction(contacts)
    peak_loop = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    t_vec, (sigma, fit, _) = best_of(vectorized, 20)
    rows = []
    for name, iterate in (
        ("per-contact loop, DataFrame.itertuples (straightforward)", _rows_itertuples),
        ("per-contact loop, zipped Python lists (tuned)", _rows_tolist),
    ):
        t_loop, looped = best_of(lambda iterate=iterate: _loop_reduction(contacts, iterate), 3)
        difference = max(abs(fit[k] - looped[k]) for k in fabric.ANISOTROPIES)
        difference = max(difference, abs(sigma[0, 0] - looped["sigma"][0]) / abs(sigma[0, 0]))
        rows.append(
            {
                "method": name,
                "seconds": t_loop,
                "contacts_per_s": n_contacts / t_loop,
                "peak_memory_MB": peak_loop / 1e6,
                "vectorized_speedup": t_loop / t_vec,
                "max_difference": difference,
            }
        )
    rows.insert(
        0,
        {
            "method": "vectorized (numpy): stress + a_c, a_ln, a_fn, a_ft",
            "seconds": t_vec,
            "contacts_per_s": n_contacts / t_vec,
            "peak_memory_MB": peak_vectorized / 1e6,
            "vectorized_speedup": 1.0,
            "max_difference": 0.0,
        },
    )
    return {"reduction": pd.DataFrame(rows)}
