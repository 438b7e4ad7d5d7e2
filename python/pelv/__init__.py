"""pelv from Python: compile, solve and sweep static musculoskeletal force
models written in the pelv language.

    >>> import pelv
    >>> m = pelv.load("lib-models/pelvis/pelvis.pelv")
    >>> s = m.solve(hip_flexion="30 deg")
    >>> s.forces.sort_values("force_n").tail()

Plain floats are SI (rad, m, N, kg); strings carry a unit as ``--set`` reads
them (``"30 deg"``, ``"200 N"``). Tables are pandas DataFrames when pandas is
installed, dicts of columns otherwise. The numbers are those of the command
line (``pelv solve --format json``, ``pelv run``), digit for digit.
"""

from __future__ import annotations

import csv
import io
import json
import math
import warnings
from typing import Any, Dict, Iterable, List, NamedTuple, Optional

from . import _pelv

__all__ = [
    "load",
    "CHUNK",
    "Model",
    "Solution",
    "Problem",
    "Param",
    "Diagnostic",
    "ModelError",
    "SolveError",
    "PelvWarning",
    "Columns",
]
__version__ = _pelv.__version__
#: Postures solved with one reused solver (``pelv run``'s chunks): a slice of
#: postures that starts at a multiple of CHUNK is solved exactly as in the
#: whole run, which is how shards and Dask partitions match it.
CHUNK: int = _pelv.CHUNK


class Diagnostic(NamedTuple):
    """One diagnostic of the compiler, as ``pelv check`` prints it."""

    code: str
    severity: str
    message: str
    file: Optional[str]
    line: Optional[int]
    column: Optional[int]
    help: Optional[str]
    rendered: str


class ModelError(Exception):
    """A model that does not compile, or a call it refuses (an unknown
    param, a value without the right unit). The first error's fields are
    attributes; ``diagnostics`` holds them all."""

    def __init__(self, diagnostics: List[Diagnostic]):
        self.diagnostics = diagnostics
        errors = [d for d in diagnostics if d.severity == "error"] or diagnostics
        first = errors[0]
        self.code = first.code
        self.message = first.message
        self.file = first.file
        self.line = first.line
        self.column = first.column
        self.help = first.help
        super().__init__("\n".join(d.rendered.rstrip() for d in errors))


class SolveError(ModelError):
    """The solver found no answer at the posture (infeasible, unbounded,
    out of iterations); the diagnostics say which constraints."""


class PelvWarning(UserWarning):
    """A compiler or solver warning (code W....)."""


class Param(NamedTuple):
    name: str
    default: float
    unit: str
    dimension: str


def _diags(raw) -> List[Diagnostic]:
    return [Diagnostic(*d) for d in raw]


def _warn(raw) -> None:
    for d in _diags(raw):
        where = f" ({d.file}:{d.line}:{d.column})" if d.file else ""
        warnings.warn(f"{d.code}: {d.message}{where}", PelvWarning, stacklevel=3)


def _raise(e: Exception):
    raw, solver = e.args
    cls = SolveError if solver else ModelError
    raise cls(_diags(raw)) from None


def _sets(params: Dict[str, Any]):
    out = []
    for k, v in params.items():
        if isinstance(v, str):
            out.append((k, v))
        else:
            out.append((k, float(v)))
    return out


def _pandas():
    try:
        import pandas

        return pandas
    except ImportError:
        return None


class Columns(dict):
    """A table as a dict of columns, where pandas is not installed; like a
    DataFrame it has ``attrs``."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.attrs: Dict[str, Any] = {}


def _frame(columns: Dict[str, list], index: Optional[str] = None):
    pd = _pandas()
    if pd is None:
        return Columns(columns)
    df = pd.DataFrame(columns)
    if index is not None:
        df = df.set_index(index)
    return df


def _read_csv(text: str) -> Dict[str, list]:
    """The CSV of ``pelv run`` as columns: numbers as floats (Python's
    float() reads the CLI's shortest form back exactly), an empty cell of
    a failed posture as NaN, ``status`` as text."""
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        return {}
    head, body = rows[0], rows[1:]
    cols: Dict[str, list] = {h: [] for h in head}
    for r in body:
        for h, cell in zip(head, r):
            if h == "status":
                cols[h].append(cell)
            else:
                cols[h].append(float(cell) if cell != "" else math.nan)
    return cols


class Solution:
    """The answer at one posture. ``json`` is the object of ``pelv solve
    --format json``; ``forces`` (one row per element: kind, force_n,
    stress_mpa), ``joints`` (x_n, y_n, z_n, axes and, for hinges and welds,
    mx_nm, my_nm, mz_nm) and ``stages`` (kind, status, objective, ...) are
    tables indexed by name."""

    def __init__(self, data: dict):
        self.json = data
        self.params: Dict[str, float] = dict(data["params"])
        self.residual: float = data["equilibrium_residual_n"]

    def _table(self, key: str):
        items = self.json[key]
        names: List[str] = []
        for it in items:
            for k in it:
                if k not in names:
                    names.append(k)
        cols = {k: [it.get(k) for it in items] for k in names}
        return _frame(cols, index="name")

    @property
    def forces(self):
        return self._table("forces")

    @property
    def joints(self):
        return self._table("joints")

    @property
    def stages(self):
        return self._table("stages")

    def force(self, name: str) -> float:
        """The force of one element in N."""
        for f in self.json["forces"]:
            if f["name"] == name:
                return f["force_n"]
        raise KeyError(name)

    def __repr__(self) -> str:
        st = ", ".join(f"{s['name']}: {s['status']}" for s in self.json["stages"])
        return f"<pelv.Solution of {self.json['model']} ({st})>"


class Problem:
    """One stage lowered at a posture, as ``pelv compile --emit json``
    writes it, in Clarabel's form: minimise ½xᵀPx + qᵀx subject to
    Ax + s = b, s in ``cones`` (the first ``zero_rows`` rows are
    equalities). ``P`` (upper triangle) and ``A`` are scipy.sparse CSC
    matrices; ``rows`` and ``columns`` name every row and column. The
    problem is scaled as pelv's solver sees it."""

    def __init__(self, data: dict):
        import numpy as np
        import scipy.sparse as sp

        def csc(m):
            return sp.csc_matrix(
                (
                    np.asarray(m["nzval"], dtype=float),
                    np.asarray(m["rowval"], dtype=np.int64),
                    np.asarray(m["colptr"], dtype=np.int64),
                ),
                shape=(m["m"], m["n"]),
            )

        self.json = data
        self.stage: str = data["stage"]
        self.kind = data["kind"]
        self.columns: List[str] = data["columns"]
        self.rows: List[str] = data["rows"]
        self.zero_rows: int = data["zero_rows"]
        self.cones = data["cones"]
        self.P = csc(data["P"])
        self.A = csc(data["A"])
        self.q = np.asarray(data["q"], dtype=float)
        self.b = np.asarray(data["b"], dtype=float)

    def __repr__(self) -> str:
        return (
            f"<pelv.Problem {self.stage}: {len(self.rows)} rows x "
            f"{len(self.columns)} columns>"
        )


class Model:
    """A compiled model without errors (see :func:`load`)."""

    def __init__(self, inner, path: str):
        self._m = inner
        self.path = path

    @property
    def name(self) -> str:
        return self._m.name

    @property
    def params(self) -> Dict[str, Param]:
        """Every param: its default in SI, the SI unit and the dimension."""
        return {p[0]: Param(*p) for p in self._m.params()}

    @property
    def stages(self) -> List[str]:
        return self._m.stages()

    @property
    def studies(self) -> List[str]:
        return self._m.studies()

    def solve(self, *, max_iter: Optional[int] = None, **params) -> Solution:
        """Solves the stages in order with params set (floats SI, strings
        with a unit): ``m.solve(hip_flexion="30 deg", hand_load=50.0)``."""
        try:
            text, warns = self._m.solve(_sets(params), max_iter)
        except _pelv.Failure as e:
            _raise(e)
        _warn(warns)
        return Solution(json.loads(text))

    def _table(self, call):
        try:
            text, warns, fail, solver = call()
        except _pelv.Failure as e:
            _raise(e)
        _warn(warns)
        if fail:
            first = _diags(fail)[0]
            warnings.warn(
                f"some postures failed; the first: {first.code}: {first.message}",
                PelvWarning,
                stacklevel=3,
            )
        table = _frame(_read_csv(text))
        table.attrs["solver"] = json.loads(solver)
        return table

    def run(self, study: str, *, max_iter: Optional[int] = None, **params):
        """Runs a study of the model, one row per posture, the columns of
        ``pelv run --study STUDY`` (a failed posture has NaN and its error
        in ``status``). ``attrs["solver"]`` says how the postures were
        answered, as ``"solver"`` of ``pelv run --format json`` does:
        ``postures``, ``certified``, ``answers_certified``, ``fell_back``,
        ``stage_solves_certified``, ``stage_solves_fell_back``."""
        return self._table(lambda: self._m.run(study, _sets(params), max_iter))

    def sweep(
        self,
        values: Dict[str, Iterable[Any]],
        *,
        paired: bool = False,
        max_iter: Optional[int] = None,
        **params,
    ):
        """Solves a grid of postures made here: the cartesian product of the
        values (the first key outermost), or with ``paired=True`` row i of
        every column as posture i (Monte Carlo samples). Values are floats
        in SI or strings with a unit; other params as keywords. One table,
        solved in parallel chunks as ``pelv run`` does, with
        ``attrs["solver"]`` as :meth:`run` has it."""
        names = list(values)
        cols = [[self._si(n, v) for v in values[n]] for n in names]
        return self._table(
            lambda: self._m.sweep(names, cols, not paired, _sets(params), max_iter)
        )

    def problem(self, stage: str, *, max_iter: Optional[int] = None, **params) -> Problem:
        """Stage ``stage`` lowered at a posture (earlier stages solved
        first), as scipy.sparse matrices with row and column names."""
        try:
            text = self._m.problem(stage, _sets(params), max_iter)
        except _pelv.Failure as e:
            _raise(e)
        return Problem(json.loads(text))

    def _si(self, name: str, v: Any) -> float:
        if isinstance(v, str):
            try:
                return self._m.si(name, v)
            except _pelv.Failure as e:
                _raise(e)
        return float(v)

    def __repr__(self) -> str:
        return f"<pelv.Model {self.name} from {self.path!r}>"


def load(path: str) -> Model:
    """Compiles the model at ``path`` (and its imports). Errors raise
    :class:`ModelError` with code, message, file, line and column; warnings
    become :class:`PelvWarning` warnings."""
    inner, raw = _pelv.load(str(path))
    if inner is None:
        raise ModelError(_diags(raw))
    _warn(raw)
    return Model(inner, str(path))
