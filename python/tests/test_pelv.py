"""The Python package against the command line and known answers."""

import io
import json
import math
import warnings

import numpy as np
import pandas as pd
import pytest
import scipy.sparse

import pelv

PELVIS = "lib-models/pelvis/pelvis.pelv"
ELBOW = "examples/elbow.pelv"


def without_times(sol_json):
    """The solve JSON without the wall-clock solve times, which differ
    between any two runs; everything else must match to the last digit."""
    out = json.loads(json.dumps(sol_json))
    for st in out["stages"]:
        st.pop("solve_time_s")
    return out


def test_solve_equals_cli_json(root, cli):
    m = pelv.load(str(root / PELVIS))
    s = m.solve(hip_flexion="30 deg", hand_load=50.0)
    ref = json.loads(
        cli("solve", PELVIS, "--set", "hip_flexion=30deg", "--set", "hand_load=50N",
            "--format", "json")
    )
    assert without_times(s.json) == without_times(ref)
    # The tables hold the same numbers, exactly.
    f = s.forces
    for row in ref["forces"]:
        assert f.loc[row["name"], "force_n"] == row["force_n"]
    j = s.joints
    for row in ref["joints"]:
        assert j.loc[row["name"], "x_n"] == row["x_n"]
    assert list(s.stages.index) == [st["name"] for st in ref["stages"]]
    # Each stage says its answer passed the certificate of optimality.
    assert list(s.stages["certified"]) == [True, True]
    assert s.params["hip_flexion"] == pytest.approx(math.radians(30), rel=1e-14)


def test_params_names_defaults_units(root):
    m = pelv.load(str(root / PELVIS))
    p = m.params
    assert p["hip_flexion"].default == 0.0 and p["hip_flexion"].unit == "rad"
    assert p["hand_x"].default == pytest.approx(0.4, rel=1e-15)
    assert p["hand_x"].unit == "m"
    assert p["body_mass"].default == 75.0 and p["body_mass"].unit == "kg"
    assert p["hand_load"].unit == "N" and p["hand_load"].dimension == "a force"


def test_floats_are_si_strings_carry_units(root):
    m = pelv.load(str(root / ELBOW))
    a = m.solve(elbow_flexion="90 deg")
    b = m.solve(elbow_flexion=math.pi / 2)
    assert without_times(a.json) == without_times(b.json)


def test_run_equals_cli_csv(root, cli):
    m = pelv.load(str(root / ELBOW))
    df = m.run("elbow_angle")
    # pandas reads the CLI's shortest floats back exactly.
    ref = pd.read_csv(io.StringIO(cli("run", ELBOW, "--study", "elbow_angle")))
    assert list(df.columns) == list(ref.columns)
    # pandas reads a column of zeros as integers; the values are compared
    # exactly.
    pd.testing.assert_frame_equal(df, ref, check_exact=True, check_dtype=False)
    assert len(df) == 9 and (df["status"] == "solved").all()


def test_a_table_says_how_its_postures_were_answered(root, cli, monkeypatch):
    """``attrs["solver"]`` of a study's table is the ``"solver"`` object of
    ``pelv run --format json``, with pandas and without it."""
    study = "examples/pelvis_asymmetric_load.pelv"
    ref = json.loads(cli("run", study, "--study", "asymmetric_load", "--format", "json"))
    m = pelv.load(str(root / study))
    df = m.run("asymmetric_load")
    assert df.attrs["solver"] == ref["solver"]
    assert df.attrs["solver"]["postures"] == len(df) == 28
    assert df.attrs["solver"]["answers_certified"] == 28
    monkeypatch.setattr(pelv, "_pandas", lambda: None)
    cols = m.run("asymmetric_load")
    assert isinstance(cols, pelv.Columns) and isinstance(cols, dict)
    assert len(cols["status"]) == 28
    assert cols.attrs["solver"] == ref["solver"]


def test_sweep_is_the_study(root):
    """A sweep made in Python over the values of a study gives its table,
    digit for digit (the study `hand_load` sweeps 0 N to 150 N by 25 N, values
    a float list gives exactly)."""
    m = pelv.load(str(root / ELBOW))
    df = m.sweep({"hand_weight": [0.0, 25.0, 50.0, 75.0, 100.0, 125.0, 150.0]})
    ref = m.run("hand_load")
    pd.testing.assert_frame_equal(df, ref, check_exact=True)
    strings = m.sweep({"hand_weight": ["0 N", "25 N", "50 N", "75 N", "100 N", "125 N", "150 N"]})
    pd.testing.assert_frame_equal(strings, ref, check_exact=True)


def test_sweep_grid_and_paired(root):
    m = pelv.load(str(root / ELBOW))
    grid = m.sweep({"elbow_flexion": ["30 deg", "60 deg"], "hand_weight": [0.0, 20.0, 40.0]})
    assert len(grid) == 6
    assert list(grid["hand_weight"]) == [0, 20, 40, 0, 20, 40]
    assert grid["elbow_flexion"].iloc[3] == pytest.approx(math.radians(60), rel=1e-14)
    paired = m.sweep({"elbow_flexion": ["30 deg", "60 deg"], "hand_weight": [0.0, 20.0]},
                     paired=True)
    assert len(paired) == 2
    # The first posture of a chunk is solved by a new solver, as `solve` does:
    # the same digits. Later ones reuse it (updated in place), which moves
    # the answer within the solver's tolerance.
    first = m.solve(elbow_flexion="30 deg", hand_weight=0.0)
    assert paired["biceps_long.force_n"].iloc[0] == first.force("biceps_long")
    second = m.solve(elbow_flexion="60 deg", hand_weight=20.0)
    assert paired["biceps_long.force_n"].iloc[1] == pytest.approx(
        second.force("biceps_long"), rel=1e-4)


def test_problem_as_scipy(root, cli):
    m = pelv.load(str(root / ELBOW))
    p = m.problem("endurance", elbow_flexion="90 deg")
    ref = json.loads(cli("compile", ELBOW, "--stage", "endurance", "--emit", "json",
                         "--set", "elbow_flexion=90deg"))[0]
    assert isinstance(p.A, scipy.sparse.csc_matrix)
    assert p.A.shape == (len(p.rows), len(p.columns))
    assert p.rows == ref["rows"] and p.columns == ref["columns"]
    assert (p.A.toarray() == _dense(ref["A"])).all()
    assert list(p.b) == ref["b"] and list(p.q) == ref["q"]
    assert p.zero_rows == ref["zero_rows"]


def _dense(m):
    a = np.zeros((m["m"], m["n"]))
    for c in range(m["n"]):
        for k in range(m["colptr"][c], m["colptr"][c + 1]):
            a[m["rowval"][k], c] = m["nzval"][k]
    return a


def test_model_error_has_code_and_place(root):
    # `-hip_flexon` at line 5, column 27 names no param (E0101).
    f = root / "tests/ui/names/unknown_value.pelv"
    with pytest.raises(pelv.ModelError) as e:
        pelv.load(str(f))
    err = e.value
    assert err.code == "E0101"
    assert err.file is not None and err.file.endswith("unknown_value.pelv")
    assert (err.line, err.column) == (5, 27)
    assert "hip_flexion" in (err.help or "")


def test_unknown_param_and_bad_unit(root):
    m = pelv.load(str(root / ELBOW))
    with pytest.raises(pelv.ModelError) as e:
        m.solve(elbow_flexon="30 deg")
    assert e.value.code == "E0401" and "elbow_flexion" in (e.value.help or "")
    with pytest.raises(pelv.ModelError) as e:
        m.solve(elbow_flexion="30 N")
    assert e.value.code == "E0402"
    with pytest.raises(pelv.ModelError) as e:
        m.run("no_such_study")
    assert e.value.code == "E0403"


def test_warnings_are_python_warnings(root):
    f = root / "tests/ui/ok/unused_param.pelv"
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        pelv.load(str(f))
    assert any(issubclass(x.category, pelv.PelvWarning) and "W0002" in str(x.message)
               for x in w)


def test_the_readme_example_runs(root, monkeypatch):
    """The README's Python example, as it is printed, from the repository's
    root (its paths are relative to it): a study it names must exist."""
    text = (root / "README.md").read_text()
    section = text.split("## From Python", 1)[1]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(root)
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)
    assert scope["df"].attrs["solver"]["postures"] == len(scope["df"]) == 13
    assert scope["p"].A.shape[1] == len(scope["p"].columns)
