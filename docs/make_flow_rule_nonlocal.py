"""Print the flow rule Fr(h / h_stop) of the threshold models of issue 14 (glass beads).

Run: python docs/make_flow_rule_nonlocal.py  (about 1 s). Every number of the
"Local threshold profile" section of docs/continuum.md comes from this script.

Models, all with the Jop law mu_s = tan 20.9 deg, mu_2 = tan 32.76 deg, I_0 = 0.279 and
the Forterre-Pouliquen stop curve (theta_1 = 20.9 deg, theta_2 = 32.76 deg, L = 0.825 mm),
d = 0.5 mm, kappa = 1:

* uniform: today's law without thickness curve (threshold tan theta_1 everywhere); h_stop
  of the x axis from the curve (the model itself has none);
* arrest: the default thickness model, the layer stops below h_stop of the curve and flows
  on the law alone (threshold tan theta_1) above it;
* layer-wide: ``thickness_model="threshold"``, mu_d(h) for the whole layer;
* local-FP: CalibratedThreshold on the curve (base), mu_d(zeta) = tan theta_stop(zeta);
* local-FP-walls: the same with the distance to the nearest of base and surface;
* local-exp: ExponentialThreshold, mu_d(0) = tan theta_2, mu_d(inf) = tan theta_1, decay
  length lambda fitted so that its h_stop equals the curve's at 25 deg (and a lambda sweep).
"""

from __future__ import annotations

import math

import numpy as np

from continuum.flows.incline import flow_rule
from continuum.laws.nonlocal_threshold import CalibratedThreshold, ExponentialThreshold
from continuum.laws.thickness import ForterrePouliquen
from continuum.material import JOP_GLASS_BEADS, Material

MAT = Material()  # d = 0.5 mm glass beads
T1, T2, L = 20.9, 32.76, 0.825e-3
BETA = 0.136
FP = ForterrePouliquen(T1, T2, L)
ALPHAS = np.array([22.0, 25.0, 28.0, 31.0])
RATIOS = np.array([1.5, 2.0, 3.0, 5.0, 10.0, 20.0])


def tand(x: float) -> float:
    return math.tan(math.radians(x))


def exp_profile(decay_m: float) -> ExponentialThreshold:
    return ExponentialThreshold(tand(T1), tand(T2) - tand(T1), decay_m)


def lambda_matching_fp(alpha: float) -> float:
    """lambda (m) with lambda ln[(t2 - t1) / (tan a - t1)] = h_stop^FP(alpha)."""
    t1, t2 = tand(T1), tand(T2)
    return float(FP.h_stop(alpha)) / math.log((t2 - t1) / (tand(alpha) - t1))


def table(name: str, pressure: str, **kw: object) -> None:
    thr = kw.get("threshold")
    hs = (FP if thr is None else thr).h_stop(ALPHAS)  # type: ignore[union-attr]
    h = hs[:, None] * RATIOS[None, :]
    fr = flow_rule(
        ALPHAS,
        h,
        JOP_GLASS_BEADS,
        kw.get("thickness"),
        MAT,
        pressure=pressure,
        threshold=thr,
        n_points=801,
        thickness_model=kw.get("thickness_model", "arrest"),
    )  # type: ignore[arg-type]
    ratio = fr.froude / (BETA * RATIOS[None, :])
    ls_beta = float(np.sum(fr.froude * RATIOS) / np.sum(RATIOS**2 * np.ones_like(fr.froude)))
    print(
        f"\n{name} ({pressure}): Fr at h/h_stop = {RATIOS.tolist()}; beta h/h_stop = "
        f"{np.round(BETA * RATIOS, 3).tolist()}"
    )
    for a, row, rr in zip(ALPHAS, fr.froude, ratio, strict=True):
        print(
            f"  alpha {a:4.1f}: Fr "
            + " ".join(f"{x:7.4f}" for x in row)
            + "   Fr/(beta h/h_stop) "
            + " ".join(f"{x:5.2f}" for x in rr)
        )
    dev = np.max(np.abs(ratio - 1.0))
    print(
        f"  max |Fr/(beta h/h_stop) - 1| over the table: {dev:.3f}; least-squares beta "
        f"{ls_beta:.4f}"
    )


def main() -> None:
    lam = lambda_matching_fp(25.0)
    print(
        f"h_stop^FP(25 deg) = {float(FP.h_stop(25.0)) / MAT.d:.3f} d; "
        f"lambda matching it = {lam / MAT.d:.3f} d"
    )
    print(
        "exponential h_stop / FP h_stop at",
        ALPHAS.tolist(),
        ":",
        np.round(exp_profile(lam).h_stop(ALPHAS) / FP.h_stop(ALPHAS), 3).tolist(),
    )
    for pressure in ("hydrostatic", "modified"):
        table("uniform threshold (no thickness law)", pressure)
        table("arrest at h_stop (the default thickness model)", pressure, thickness=FP)
        table(
            "layer-wide mu_d(h) (thickness_model='threshold')",
            pressure,
            thickness=FP,
            thickness_model="threshold",
        )
        table("local, calibrated on FP (base)", pressure, threshold=CalibratedThreshold(FP))
        table(
            "local, calibrated on FP (walls)", pressure, threshold=CalibratedThreshold(FP, "walls")
        )
        table(
            f"local, exponential lambda = {lam / MAT.d:.2f} d (base)",
            pressure,
            threshold=exp_profile(lam),
        )
    print("\nlambda sweep (modified), Fr / (beta h/h_stop) at 25 deg, h/h_stop =", RATIOS.tolist())
    for lam_d in (0.25, 0.5, 1.0, 2.0, 4.0):
        prof = exp_profile(lam_d * MAT.d)
        hs = float(prof.h_stop(25.0))
        fr = flow_rule(
            [25.0], hs * RATIOS, JOP_GLASS_BEADS, None, MAT, threshold=prof, n_points=801
        )
        print(
            f"  lambda {lam_d:4.2f} d (h_stop {hs / MAT.d:6.3f} d): "
            + " ".join(f"{x:5.2f}" for x in fr.froude[0] / (BETA * RATIOS))
        )


if __name__ == "__main__":
    main()
