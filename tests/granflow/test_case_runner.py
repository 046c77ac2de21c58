"""The case runner and `granflow case ...` / `granflow run FILE.toml`, on toy cases.

The toy cases live in a temporary cases directory (GRANFLOW_CASES_DIR), so that these
tests run in seconds; the real cases are run by tests/test_cases.py.
"""

import json
import os
import subprocess
import textwrap
from pathlib import Path

import pytest

from granflow import case_runner as cr
from granflow.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[2]

TOY_RUN = '''\
"""Toy case: y = a x^2 on n points (runner tests)."""

from pathlib import Path

from granflow.case_runner import Parameter

PARAMETERS = {
    "a": Parameter("float", "1", "prefactor", 0.0, 10.0),
    "n": Parameter("int", "1", "number of points", 2, 100),
    "mode": Parameter("str", "-", "what to do", choices=("ok", "fail-check", "raise")),
    "xs": Parameter("float_list", "d", "extra abscissae", 0.0, 1.0, hi_open=True),
    "plot": Parameter("bool", "-", "write a figure"),
}


def validate(params):
    if params["n"] == 13:
        raise ValueError("n=13 is unlucky: n must not be 13")


def run(params, fast):
    if params["mode"] == "raise":
        raise RuntimeError("the toy solver diverged")
    xs = [k / (params["n"] - 1) for k in range(params["n"])] + params["xs"]
    return {"params": params, "fast": fast, "x": xs, "y": [params["a"] * x * x for x in xs]}


def check(result):
    assert result["params"]["mode"] != "fail-check", "toy check failed on purpose"
    # y = a x^2 at x = 1
    assert abs(result["y"][result["params"]["n"] - 1] - result["params"]["a"]) < 1e-12


def write(result, outdir, fmt="png"):
    path = Path(outdir) / "toy.csv"
    path.write_text("x,y\\n" + "".join(f"{x},{y}\\n" for x, y in zip(result["x"], result["y"])))
    files = [path]
    if result["params"]["plot"]:
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots()
        ax.plot(result["x"], result["y"])
        fig.savefig(Path(outdir) / f"toy.{fmt}")
        plt.close(fig)
        files.append(Path(outdir) / f"toy.{fmt}")
    return files


def report(result):
    return {"solvers": [{"name": "toy", "status": "converged", "message": "done"}],
            "results": {"y_max": max(result["y"])}}
'''

TOY_TOML = """\
# toy case
a = 2.0        # [1] prefactor
n = 5          # [1] number of points
mode = "ok"    # what to do
xs = [0.5]     # [d] extra abscissae
plot = true    # write a figure

[fast]
n = 3
"""

LEGACY_RUN = '''\
"""Legacy case: the older run(quick) / check / plot protocol."""


def run(quick=False):
    return {"quick": quick}


def check(result):
    assert "quick" in result


def plot(result):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    return fig
'''


@pytest.fixture
def cases_dir(tmp_path, monkeypatch):
    root = tmp_path / "cases"
    (root / "toy").mkdir(parents=True)
    (root / "toy" / "run.py").write_text(TOY_RUN)
    (root / "toy" / "case.toml").write_text(TOY_TOML)
    (root / "legacy").mkdir()
    (root / "legacy" / "run.py").write_text(LEGACY_RUN)
    (root / "data").mkdir()  # no run.py: not a case
    monkeypatch.setenv(cr.CASES_ENV, str(root))
    return root


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0, err
    assert err.startswith("granflow: error:"), err
    return err


# --- parameters -------------------------------------------------------------------------


def test_parameter_types_and_ranges():
    p = cr.Parameter("float", "1", "restitution", 0.0, 1.0)
    assert p.coerce("e", 1) == 1.0
    assert isinstance(p.coerce("e", 1), float)
    assert p.allowed() == "a number in [0, 1]"
    with pytest.raises(ValueError, match=r"e=True has the wrong type: e must be a number"):
        p.coerce("e", True)  # a TOML boolean is not a number
    with pytest.raises(ValueError, match=r"e='0.5' has the wrong type"):
        p.coerce("e", "0.5")
    with pytest.raises(ValueError, match=r"e=1.5 is out of range: e must be a number in \[0, 1\]"):
        p.coerce("e", 1.5)
    with pytest.raises(ValueError, match="out of range"):
        p.coerce("e", float("nan"))
    half_open = cr.Parameter("float", "d", "spacing", 1.0, 2.0, hi_open=True)
    assert half_open.coerce("lam", 1.0) == 1.0
    with pytest.raises(ValueError, match=r"in \[1, 2\)"):
        half_open.coerce("lam", 2.0)
    n = cr.Parameter("int", "1", "count", 2, 100)
    with pytest.raises(ValueError, match=r"n=20.0 has the wrong type: n must be an integer"):
        n.coerce("n", 20.0)
    assert cr.Parameter("int", "1", "count", lo=2).allowed() == "an integer >= 2"
    s = cr.Parameter("str", "-", "spacing", choices=("log", "linear"))
    with pytest.raises(ValueError, match=r"spacing='cubic' is out of range: .*'log', 'linear'"):
        s.coerce("spacing", "cubic")
    lst = cr.Parameter("float_list", "1", "mus", 0.0, 10.0, lo_open=True)
    assert lst.coerce("mu", [1, 0.5]) == [1.0, 0.5]
    with pytest.raises(ValueError, match="out of range"):
        lst.coerce("mu", [0.5, 0.0])
    with pytest.raises(ValueError, match="out of range"):
        lst.coerce("mu", [])
    with pytest.raises(ValueError, match="wrong type"):
        lst.coerce("mu", 0.5)
    with pytest.raises(ValueError, match="kind"):
        cr.Parameter("complex", "1", "z")


def test_parse_set_reads_toml_values_and_bare_words():
    got = cr.parse_set(["a=3", "b=0.5", "c=true", "d=[0.1, 0.2]", "e=log", "f = 1e-3"])
    assert got == {"a": 3, "b": 0.5, "c": True, "d": [0.1, 0.2], "e": "log", "f": 1e-3}
    with pytest.raises(ValueError, match="expected KEY=VALUE"):
        cr.parse_set(["a"])
    with pytest.raises(ValueError, match="cannot be set"):
        cr.parse_set(["case=toy"])


def test_layering_defaults_fast_user_set(cases_dir):
    case = cr.get_case("toy")
    assert case.defaults()["n"] == 5
    assert case.defaults(fast=True)["n"] == 3
    user = {"case": "toy", "a": 3, "fast": {"a": 4.0}}
    assert cr.resolve(case, user=user)["a"] == 3.0
    assert cr.resolve(case, fast=True, user=user)["a"] == 4.0
    assert cr.resolve(case, fast=True, user=user, sets={"a": 5})["a"] == 5.0
    assert cr.resolve(case, fast=True, user=user)["n"] == 3  # from the case's [fast] table
    with pytest.raises(ValueError, match="n=13 is unlucky"):
        cr.resolve(case, sets={"n": 13})  # the case's own cross-check
    with pytest.raises(ValueError, match=r"--set: unknown key 'aa' .* \(did you mean 'a'\?\)"):
        cr.resolve(case, sets={"aa": 1})


def test_case_toml_must_give_every_parameter(cases_dir):
    (cases_dir / "toy" / "case.toml").write_text(TOY_TOML.replace("plot = true", ""))
    with pytest.raises(ValueError, match=r"missing parameter\(s\) \['plot'\]"):
        cr.get_case("toy").defaults()


# --- discovery and listing ---------------------------------------------------------------


def test_discover_and_list(cases_dir, capsys):
    assert [c.name for c in cr.discover()] == ["legacy", "toy"]
    assert main(["case", "list"]) == 0
    out = capsys.readouterr().out
    assert "toy     Toy case: y = a x^2 on n points (runner tests)." in out
    assert "data" not in out
    assert main(["case", "list", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["cases"]
    assert [r["name"] for r in rows] == ["legacy", "toy"]


def test_show_lists_parameters_with_units(cases_dir, capsys):
    assert main(["case", "show", "toy"]) == 0
    out = capsys.readouterr().out
    assert "n = 5 (fast: 3)  [1]  number of points; an integer in [2, 100]" in out
    assert main(["case", "show", "toy", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)["parameters"]}
    assert rows["xs"]["unit"] == "d"
    assert rows["xs"]["default"] == [0.5]


def test_unknown_case_is_a_usage_error(cases_dir, capsys):
    assert main(["case", "run", "tyo"]) == 2
    err = one_error_line(capsys)
    assert "unknown case 'tyo' (did you mean 'toy'?)" in err


def test_default_case_is_phase_diagram():
    args = build_parser().parse_args(["case", "run"])
    assert args.name == "phase_diagram"


def test_real_cases_are_listed(monkeypatch, capsys):
    monkeypatch.delenv(cr.CASES_ENV, raising=False)
    assert main(["case", "list"]) == 0
    names = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert {"phase_diagram", "transitions_fig3", "rheology_fit"} <= set(names)


# --- running -----------------------------------------------------------------------------


def test_run_writes_data_figures_and_record(cases_dir, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["case", "run", "toy", "--out", str(out), "--set", "a=3"]) == 0
    text = capsys.readouterr().out
    assert f"figure: {out / 'toy.png'}" in text
    assert (out / "toy.csv").read_text().splitlines()[0] == "x,y"
    rec = json.loads((out / "run.json").read_text())
    assert rec["parameters"] == {"a": 3.0, "n": 5, "mode": "ok", "xs": [0.5], "plot": True}
    assert rec["units"]["parameters"]["xs"] == "d"  # units mirror the record (docs/cli.md)
    assert rec["status"] == "ok"
    assert rec["check"] == "passed"
    assert rec["fast"] is False
    assert rec["granflow_version"] not in ("", None)
    assert rec["wall_time_s"] >= rec["compute_time_s"] >= 0.0
    assert rec["solvers"] == [{"name": "toy", "status": "converged", "message": "done"}]
    assert rec["results"]["y_max"] == 3.0
    assert set(rec["files"]) == {"toy.csv", "toy.png"}
    assert "git" in rec  # None outside a git work tree


def test_fast_and_default_output_dir(cases_dir, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["case", "run", "toy", "--fast", "--quiet"]) == 0
    assert capsys.readouterr().out == ""
    rec = json.loads((tmp_path / "granflow-out" / "toy" / "run.json").read_text())
    assert rec["parameters"]["n"] == 3
    assert rec["fast"] is True


def test_json_output_is_one_object(cases_dir, tmp_path, capsys):
    assert main(["case", "run", "toy", "--out", str(tmp_path), "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["outdir"] == str(tmp_path)
    assert rec["case"] == "toy"


def test_failed_check_and_failed_computation_exit_1(cases_dir, tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["case", "run", "toy", "--out", str(out), "--set", "mode=fail-check"]) == 1
    assert "toy check failed on purpose" in capsys.readouterr().err
    rec = json.loads((out / "run.json").read_text())
    assert rec["status"] == "check-failed"
    assert (out / "toy.csv").exists()  # the outputs are still written, for inspection
    out = tmp_path / "r"
    assert main(["case", "run", "toy", "--out", str(out), "--set", "mode=raise"]) == 1
    assert "RuntimeError: the toy solver diverged" in capsys.readouterr().err
    assert json.loads((out / "run.json").read_text())["status"] == "failed"


def test_legacy_case_runs_and_saves_its_plot(cases_dir, tmp_path):
    res = cr.run_case(cr.get_case("legacy"), {}, tmp_path, fast=True)
    assert res.status == "ok"
    assert res.result == {"quick": True}
    assert res.figures == (tmp_path / "legacy.png",)


# --- bad input: one line, exit status 2 ----------------------------------------------------


@pytest.mark.parametrize(
    ("line", "expected"),
    [
        (
            "aa = 1.0",
            "unknown key 'aa' (value 1.0) for case 'toy' (did you mean 'a'?); "
            "allowed keys: a, mode, n, plot, xs",
        ),
        ("a = true", "a=True has the wrong type: a must be a number in [0, 10]"),
        ("n = 2.5", "n=2.5 has the wrong type: n must be an integer in [2, 100]"),
        ("a = 11.0", "a=11.0 is out of range: a must be a number in [0, 10]"),
        (
            "xs = [0.5, 1.0]",
            "xs=[0.5, 1.0] is out of range: xs must be a non-empty list of numbers, each in [0, 1)",
        ),
        (
            'mode = "fast"',
            "mode='fast' is out of range: mode must be one of 'ok', 'fail-check', 'raise'",
        ),
    ],
)
def test_bad_user_file_one_line_exit_2(cases_dir, tmp_path, capsys, line, expected):
    path = tmp_path / "mine.toml"
    path.write_text(f'case = "toy"\n{line}\n')
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    err = one_error_line(capsys)
    assert f"{path}: {expected}" in err
    assert not (tmp_path / "o").exists()  # nothing ran


def test_bad_case_file_in_the_case_folder_exit_2(cases_dir, tmp_path, capsys):
    toml = cases_dir / "toy" / "case.toml"
    toml.write_text(TOY_TOML.replace("a = 2.0", "a = -1.0"))
    assert main(["case", "run", "toy", "--out", str(tmp_path)]) == 2
    assert f"{toml}: a=-1.0 is out of range" in one_error_line(capsys)
    toml.write_text(TOY_TOML.replace("n = 3", "m = 3"))  # in the [fast] table
    assert main(["case", "run", "toy", "--fast", "--out", str(tmp_path)]) == 2
    assert f"{toml} [fast]: unknown key 'm'" in one_error_line(capsys)
    toml.write_text(TOY_TOML.replace("a = 2.0", "a = "))
    assert main(["case", "run", "toy", "--out", str(tmp_path)]) == 2
    assert "invalid TOML" in one_error_line(capsys)


def test_bad_set_exit_2(cases_dir, tmp_path, capsys):
    assert main(["case", "run", "toy", "--out", str(tmp_path), "--set", "n=1"]) == 2
    assert "--set: n=1 is out of range: n must be an integer in [2, 100]" in one_error_line(capsys)
    assert main(["case", "run", "toy", "--set", "n"]) == 2
    assert "expected KEY=VALUE" in one_error_line(capsys)


def test_user_file_must_name_a_known_case(cases_dir, tmp_path, capsys):
    path = tmp_path / "mine.toml"
    path.write_text("a = 1.0\n")
    assert main(["run", str(path)]) == 2
    assert "the file must name its case" in one_error_line(capsys)
    path.write_text('case = "tyo"\n')
    assert main(["run", str(path)]) == 2
    assert "unknown case 'tyo'" in one_error_line(capsys)
    assert main(["run", str(tmp_path / "missing.toml")]) == 2
    assert "does not exist" in one_error_line(capsys)


def test_user_file_runs_with_its_values(cases_dir, tmp_path, monkeypatch):
    path = tmp_path / "my_toy.toml"
    path.write_text(
        textwrap.dedent(
            """\
            case = "toy"
            a = 4.0      # [1] only what differs from the case's case.toml
            [fast]
            n = 4
            """
        )
    )
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(path), "--fast", "--quiet", "--set", "plot=false"]) == 0
    rec = json.loads((tmp_path / "granflow-out" / "my_toy" / "run.json").read_text())
    assert rec["parameters"] == {"a": 4.0, "n": 4, "mode": "ok", "xs": [0.5], "plot": False}
    assert rec["source"] == str(path)
    assert rec["files"] == ["toy.csv"]


def test_bad_user_file_for_a_real_case_exit_2(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv(cr.CASES_ENV, raising=False)
    path = tmp_path / "pd.toml"
    path.write_text('case = "phase_diagram"\ne = 1.5\n')
    assert main(["run", str(path)]) == 2
    assert "e=1.5 is out of range: e must be a number in [0, 1]" in one_error_line(capsys)
    path.write_text('case = "phase_diagram"\nmu_min = 0.5\nmu_max = 0.2\n')
    assert main(["run", str(path)]) == 2
    assert "mu_min must be smaller than mu_max" in one_error_line(capsys)


def test_case_progress_bar_on_stderr_unless_quiet(capsys):
    # the same tqdm bar as every other command: on stderr, off with --quiet
    from granflow.progress import StepProgress

    with StepProgress("toy", quiet=False) as bar:
        bar(1, 2, "step one")
        bar(2, 2, "done")
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "toy" in captured.err
    assert "1/2" in captured.err
    assert "step one" in captured.err
    with StepProgress("toy", quiet=True) as bar:
        bar(1, 2, "x")
    assert capsys.readouterr().err == ""


def test_console_script_bad_case_file(tmp_path):
    # the installed `granflow` entry point, as a user types it: one line, exit status 2
    path = tmp_path / "pd.toml"
    path.write_text('case = "phase_diagram"\nn_mu = "many"\n')
    env = {k: v for k, v in os.environ.items() if k != cr.CASES_ENV}
    proc = subprocess.run(
        ["granflow", "run", str(path)], capture_output=True, text=True, env=env, check=False
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.strip().count("\n") == 0
    assert "n_mu='many' has the wrong type: n_mu must be an integer in [3, 2000]" in proc.stderr


def test_vector_figures(cases_dir, tmp_path, capsys):
    assert main(["case", "run", "toy", "--out", str(tmp_path), "--format", "svg"]) == 0
    assert (tmp_path / "toy.svg").read_text().lstrip().startswith("<?xml")
    assert json.loads((tmp_path / "run.json").read_text())["figure_format"] == "svg"
    capsys.readouterr()
    assert main(["case", "run", "legacy", "--out", str(tmp_path), "--format", "pdf"]) == 2
    assert "writes PNG figures only" in one_error_line(capsys)
    with pytest.raises(ValueError, match="fig_format='gif' is unknown"):
        cr.run_case(cr.get_case("toy"), cr.resolve(cr.get_case("toy")), tmp_path, fig_format="gif")


def test_a_rerun_into_the_same_folder_replaces_the_previous_run(cases_dir, tmp_path, capsys):
    assert main(["case", "run", "toy", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "toy.png").exists()
    (tmp_path / "notes.txt").write_text("mine")  # not written by the runner: left alone
    first = json.loads((tmp_path / "run.json").read_text())
    assert first["removed_from_previous_run"] == []
    assert main(["case", "run", "toy", "--out", str(tmp_path), "--format", "svg"]) == 0
    # the PNG of the first run is gone: every figure in the folder belongs to run.json
    assert not (tmp_path / "toy.png").exists()
    assert (tmp_path / "toy.svg").exists()
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["removed_from_previous_run"] == ["toy.png"]
    assert sorted(record["files"]) == sorted(
        p.name
        for p in tmp_path.iterdir()
        if p.is_file() and p.name not in ("notes.txt", "run.json")
    )
    assert (tmp_path / "notes.txt").read_text() == "mine"
    capsys.readouterr()


def test_a_corrupt_previous_run_json_is_ignored(cases_dir, tmp_path, capsys):
    (tmp_path / "run.json").write_text('{"files": ["../outside.txt", "/etc/passwd", 3]}')
    (tmp_path.parent / "outside.txt").write_text("keep")
    assert main(["case", "run", "toy", "--out", str(tmp_path)]) == 0
    assert (tmp_path.parent / "outside.txt").read_text() == "keep"
    assert json.loads((tmp_path / "run.json").read_text())["removed_from_previous_run"] == []
    capsys.readouterr()
