"""The front_erodible case's slopes figure: grid-size ticks and what the angle is. About 4 s."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import matplotlib.pyplot as plt
import pytest

from granflow import case_runner as cr

CASES_DIR = Path(__file__).resolve().parents[2] / "cases"


@pytest.fixture(scope="module")
def erodible():
    case = cr.get_case("front_erodible", CASES_DIR)
    params = cr.resolve(case, fast=True)
    return case.module, case.module.run(params, True)


def test_slopes_figure_ticks_at_the_grids_with_plain_labels(erodible):
    mod, res = erodible
    fine = res.finest
    # three grids (relabelled copies of the fast run: the figure only reads setup["cells"])
    runs = [replace(fine, setup={**fine.setup, "cells": n}) for n in (400, 800, 1600)]
    weak = replace(res.weak, setup={**res.weak.setup, "cells": 1600})
    fig = mod._slopes_figure(replace(res, runs=runs, weak=weak), plt)
    (ax,) = fig.axes
    fig.canvas.draw()
    assert list(ax.get_xticks()) == [400, 800, 1600]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["400", "800", "1600"]
    assert ax.xaxis.get_minorticklocs().size == 0  # no 3x10^2-style minor labels
    assert ax.get_ylabel() == r"slope angle $\beta$ (deg)"
    title = ax.get_legend().get_title().get_text()
    assert r"\tan\beta = \tan\alpha - \partial s/\partial x" in title
    assert "interface: bed b" in title
    plt.close(fig)
