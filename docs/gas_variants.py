"""The gas-regime variants quoted in docs/grain_rheology.md ("Gaseous regime").

Each line is one ``core_grain.gas.gas_sweep`` with the slope-1 fit <v'> = mu - mu_g (seed
eq. (5)) and the free-slope fit. About a minute on one core.

Run: python docs/gas_variants.py
"""

from __future__ import annotations

import numpy as np

from core_grain.gas import gas_sweep

MU7 = np.round(np.linspace(0.4, 1.0, 7), 3)  # mu = 0.4, 0.5, ..., 1.0
VARIANTS = [
    ("e = f = 0, M = 40, v_max = 15", dict(e=0.0, f=0.0, mus=MU7, ensemble=40, seed=1, v_max=15.0)),
    ("e = f = 0, M = 40, v_max = 30", dict(e=0.0, f=0.0, mus=MU7, ensemble=40, seed=1, v_max=30.0)),
    ("e = 0.5, f = 0, M = 40, v_max = 15",
     dict(e=0.5, f=0.0, mus=MU7, ensemble=40, seed=1, v_max=15.0)),
    ("e = 0.5, f = 0, M = 40, v_max = 30",
     dict(e=0.5, f=0.0, mus=MU7, ensemble=40, seed=1, v_max=30.0)),
    ("e = 0.5, f = 0.25, M = 40, mu = 0.4-1.0 (4 values)",
     dict(e=0.5, f=0.25, mus=np.linspace(0.4, 1.0, 4), ensemble=40, seed=1)),
    ("slower gas: v0 in [1.5, 3], v_max = 10, M = 60, seed 4, mu = 0.35-1.0 (5 values)",
     dict(e=0.0, f=0.0, mus=np.linspace(0.35, 1.0, 5), ensemble=60, seed=4, v0=(1.5, 3.0),
          v_max=10.0)),
    ("second seed: seed 2, M = 200, mu = 0.4, 0.6, 0.8, 1.0",
     dict(e=0.0, f=0.0, mus=np.array([0.4, 0.6, 0.8, 1.0]), ensemble=200, seed=2)),
]  # fmt: skip


def main() -> None:
    for label, kw in VARIANTS:
        s = gas_sweep(kw.pop("e"), kw.pop("f"), kw.pop("mus"), **kw)
        acc = ", ".join(f"{p.mean:.4f}" for p in s.points)
        sem = ", ".join(f"{p.sem:.4f}" for p in s.points)
        print(
            f"{label}: mu_g = {s.mu_g:.4f} +- {s.mu_g_err:.4f} (reduced chi2 {s.reduced_chi2:.1f});"
            f" free slope {s.slope:.3f} +- {s.slope_err:.3f}, mu_g' = {s.mu_g_free:.4f};"
            f" <v'> = {acc} (s.e. {sem}); status {s.status}"
        )


if __name__ == "__main__":
    main()
