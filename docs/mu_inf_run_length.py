"""mu_inf against the run length of the bounded-motion test (issue 12; docs/core_grain.md).

For each (e, f), the stable period-one orbit is found and continued to its end mu_p1
(core_grain.transition_points.stable_end), then mu_inf is bisected on bounded motion
over runs of N grains, started from the orbit at mu_p1, for several N. A run that
stays bounded for 2N grains stays bounded for N, so mu_inf(N) can only fall as N grows
(up to the bisection's path). Prints one line per (e, f, N) and the time taken.

Run: python docs/mu_inf_run_length.py [N ...]
"""

from __future__ import annotations

import sys
import time

from core_grain.liquid_search import find_liquid
from core_grain.params import GrainParams
from core_grain.transition_points import find_mu_inf, stable_end

POINTS = ((0.0, 0.0), (0.0, 0.25), (0.5, 0.25), (0.7, 0.25))


def main(lengths: list[int]) -> None:
    print("e     f     N      mu_p1     end              mu_inf     I_inf    time/s")
    for e, f in POINTS:
        p = GrainParams(mu=0.3, e=e, f=f)
        top, kind = stable_end(p, find_liquid(p).orbit)
        for n in lengths:
            t0 = time.perf_counter()
            mu_inf, v, _err = find_mu_inf(p, top.mu, top.z, 1e-4, n)
            dt = time.perf_counter() - t0
            print(
                f"{e:<5} {f:<5} {n:<6} {top.mu:.6f}  {kind:15s}  {mu_inf:.5f}    {v:.4f}   {dt:.1f}"
            )
            sys.stdout.flush()


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [200, 500, 1000, 2000, 5000])
