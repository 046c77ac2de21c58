"""How robust the stable liquid orbit is: the size of its basin against e (issue 12).

For each e at f = 0.25 the stable period-one orbit is taken at the middle of its window
[mu_d, mu_p1] (on the continuation path of core_grain.transition_points.stable_end), its
post-collision angular velocity is kicked by +-k, and the grain is run forward 300
grains (core_grain.orbits.liquid_state). A kick "returns" when both signs come back to
the same periodic orbit. Prints, for each e, the kicks that return.

Run: python docs/liquid_basin.py   (about a minute)
"""

from __future__ import annotations

from core_grain.liquid_search import find_liquid
from core_grain.orbits import find_orbit, liquid_state, start_from_state
from core_grain.params import GrainParams
from core_grain.transition_points import bisect_mu_d, stable_end

KICKS = (1e-8, 1e-6, 1e-4, 1e-3, 1e-2, 3e-2, 1e-1)
ES = (0.3, 0.5, 0.6, 0.7, 0.75, 0.8, 0.85, 0.9, 0.91)


def returns(e: float, f: float = 0.25) -> tuple[float, float, float, list[float]]:
    """(mu, mu_d, mu_p1, the kicks after which the grain returns to the orbit)."""
    p = GrainParams(e=e, f=f)
    orb = find_liquid(p, ("summit",)).orbit
    mu_d, z = bisect_mu_d(p, orb.mu, orb.z, 1e-9)
    low = find_orbit(p.with_mu(mu_d), z)
    path = [low]
    top, _kind = stable_end(p, low, 1e-9, path=path)
    mid = 0.5 * (mu_d + top.mu)
    o = min(path, key=lambda q: abs(q.mu - mid))
    q = p.with_mu(o.mu)
    back = []
    for k in KICKS:
        ok = True
        for sign in (1.0, -1.0):
            z = o.z.copy()
            z[2] += sign * k
            st = liquid_state(q, n_grains=300, start=start_from_state(q, z))
            ok = ok and st.kind == "periodic" and abs(st.v - o.v) < 1e-6
        if ok:
            back.append(k)
    return o.mu, mu_d, top.mu, back


def main() -> None:
    for e in ES:
        mu, lo, hi, back = returns(e)
        largest = max(back, default=0.0)
        print(
            f"e={e:<5} mu={mu:.7f} (window {lo:.7f} to {hi:.7f}) returns after kicks "
            f"{back}: largest {largest:g}"
        )


if __name__ == "__main__":
    main()
