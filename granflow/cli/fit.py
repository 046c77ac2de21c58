"""``granflow fit``: fit a friction law mu(I) to a CSV of (I, mu[, sigma]) (seed fig. 5a).

Examples::

    granflow fit --data cases/data/lammps_chute_mu_I.csv --law exponential --json
    granflow fit --data my.csv --law jop --plot fig5a.png
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from continuum.laws.fitting import LAWS, NO_COVARIANCE, UNDETERMINED, FitResult, fit_law
from granflow.cli import UsageError
from granflow.cli.output import (
    DIMENSIONLESS,
    FIT_STATUS,
    add_json_options,
    coded_status,
    emit_json,
)
from granflow.io.friction_data import load_friction_data

_FIT_EXAMPLES = """\
Examples:
  granflow fit --data cases/data/lammps_chute_mu_I.csv --law exponential --json
  granflow fit --data my.csv --law jop --plot fig5a.png
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "fit",
        help="fit mu(I) (eq. 6 or Jop et al.) to CSV data; seed fig. 5a",
        description=(
            "Fit the friction law mu_I(I) to measured points by weighted least squares. "
            "The CSV needs columns I and mu, optionally sigma (uncertainty of mu) and "
            "series (a label per point); '#' lines are comments."
        ),
        epilog=_FIT_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--data", required=True, metavar="FILE.csv", help="CSV with columns I, mu[, sigma]"
    )
    p.add_argument(
        "--law", choices=LAWS, default="exponential", help="law to fit (default: %(default)s)"
    )
    add_json_options(p)
    p.add_argument("--plot", metavar="FILE", help="save data and fit (png, svg or pdf)")
    p.add_argument(
        "--relative-sigma",
        action="store_true",
        help="treat sigma as relative weights (scale uncertainties by the scatter)",
    )
    p.add_argument("--quiet", action="store_true", help="no text output (exit status only)")
    p.set_defaults(func=run)


def _text(fit: FitResult, source: str) -> str:
    lines = [f"{fit.law_name} law fitted to {source}: {fit.message}"]
    for n, v, e, es in zip(fit.param_names, fit.values, fit.errors, fit.errors_scaled, strict=True):
        extra = f"  (scaled by sqrt(chi2/dof): ±{es:.3g})" if es > e else ""
        lines.append(f"  {n:5s} = {v:.5g} ± {e:.3g}{extra}")
    lines.append(
        f"  I range {fit.i_range[0]:.4g} .. {fit.i_range[1]:.4g}, rms residual {fit.rms:.3g}"
    )
    if fit.p_value is not None:
        lines.append(f"  chi2 = {fit.chi2:.4g} for {fit.dof} dof, p = {fit.p_value:.3g}")
    return "\n".join(lines)


def fit_json(fit: FitResult, source: str) -> dict[str, Any]:
    """``fit --json``: the fitted parameters under ``fitted`` (``params`` is for inputs)."""
    d = {("fitted" if k == "params" else k): v for k, v in fit.to_dict().items()}
    out = coded_status(d, FIT_STATUS)
    out["data"] = source
    per_param = dict.fromkeys(fit.param_names, DIMENSIONLESS)
    out["units"] = {
        "fitted": per_param,
        "uncertainties": per_param,
        "uncertainties_scaled": per_param,
        "mu_min": DIMENSIONLESS,
        "mu_max": DIMENSIONLESS,
        "i_range": DIMENSIONLESS,
        "rms": DIMENSIONLESS,
        "residuals": DIMENSIONLESS,
    }
    return out


def run(args: argparse.Namespace) -> int:
    data = load_friction_data(args.data)
    if args.relative_sigma and data.sigma is None:
        msg = f"--relative-sigma: {data.source} has no sigma column (it would be ignored)"
        raise UsageError(msg)
    try:
        fit = fit_law(
            data.i, data.mu, data.sigma, law=args.law, absolute_sigma=not args.relative_sigma
        )
    except ValueError as exc:  # the data cannot be fitted: name the file
        raise ValueError(f"{data.source}: {exc}") from None
    if args.plot:
        from granflow.plotting.rheology import plot_fits, save_figure

        ax = plot_fits(data, [fit], title=f"{args.law} law fitted to {Path(data.source).name}")
        save_figure(ax.figure, args.plot)
    if args.json:
        out = fit_json(fit, data.source)
        if args.plot:
            out["plot"] = str(args.plot)
        emit_json(out, args.pretty)
    elif not args.quiet:
        print(_text(fit, data.source))
    # A parameter at its bound is reported, not an error; data that do not determine the
    # law (too few distinct I, a singular covariance) are: the JSON says why, exit 1.
    if fit.status in (NO_COVARIANCE, UNDETERMINED) or not all(math.isfinite(v) for v in fit.values):
        print(f"granflow: result flagged: {data.source}: {fit.message}", file=sys.stderr)
        return 1
    return 0
