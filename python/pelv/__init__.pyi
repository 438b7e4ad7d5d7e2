# Type stubs of the pelv package (see __init__.py for the documentation).
from typing import Any, Dict, Iterable, List, NamedTuple, Optional, Union

import pandas
import scipy.sparse

__version__: str
CHUNK: int

Value = Union[float, int, str]
class Columns(Dict[str, List[Any]]):
    attrs: Dict[str, Any]

Table = Union["pandas.DataFrame", Columns]

class Diagnostic(NamedTuple):
    code: str
    severity: str
    message: str
    file: Optional[str]
    line: Optional[int]
    column: Optional[int]
    help: Optional[str]
    rendered: str

class ModelError(Exception):
    diagnostics: List[Diagnostic]
    code: str
    message: str
    file: Optional[str]
    line: Optional[int]
    column: Optional[int]
    help: Optional[str]
    def __init__(self, diagnostics: List[Diagnostic]) -> None: ...

class SolveError(ModelError): ...
class PelvWarning(UserWarning): ...

class Param(NamedTuple):
    name: str
    default: float
    unit: str
    dimension: str

class Solution:
    json: Dict[str, Any]
    params: Dict[str, float]
    residual: float
    @property
    def forces(self) -> Table: ...
    @property
    def joints(self) -> Table: ...
    @property
    def stages(self) -> Table: ...
    def force(self, name: str) -> float: ...

class Problem:
    json: Dict[str, Any]
    stage: str
    kind: str
    columns: List[str]
    rows: List[str]
    zero_rows: int
    cones: List[Any]
    P: scipy.sparse.csc_matrix
    A: scipy.sparse.csc_matrix
    q: Any
    b: Any

class Model:
    path: str
    @property
    def name(self) -> str: ...
    @property
    def params(self) -> Dict[str, Param]: ...
    @property
    def stages(self) -> List[str]: ...
    @property
    def studies(self) -> List[str]: ...
    def solve(self, *, max_iter: Optional[int] = ..., **params: Value) -> Solution: ...
    def run(self, study: str, *, max_iter: Optional[int] = ..., **params: Value) -> Table: ...
    def sweep(
        self,
        values: Dict[str, Iterable[Value]],
        *,
        paired: bool = ...,
        max_iter: Optional[int] = ...,
        **params: Value,
    ) -> Table: ...
    def problem(
        self, stage: str, *, max_iter: Optional[int] = ..., **params: Value
    ) -> Problem: ...

def load(path: str) -> Model: ...
