"""Global trajectory planners (the paper, III.B-C): connectivity graph -> flown walk.

Every planner is `plan(graph, start=None, **params) -> np.ndarray` of vertex indices: the sequence
of empty cells the beacon passes, backtracks included, so consecutive entries are adjacent in G,
the first entry is `start` (None: where the algorithm itself starts) and every vertex appears at
least once. Its parameters are keyword-only with a number as default; the registry reads them off
the signature, so a new planner is one module plus one line in PLANNERS, and `plan`, `compare` and
bench/planning.py offer it, its parameters and their defaults.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from planning.graph import ConnectivityGraph
from planning.routes import aca, best, dfs, greedy

Number = int | float


def _keyword_defaults(fn: Callable[..., object]) -> Mapping[str, Number]:
    """The keyword-only parameters of a planner and their defaults (int or float: their type)."""
    out = {}
    for p in inspect.signature(fn).parameters.values():
        if p.kind is p.KEYWORD_ONLY:
            if type(p.default) not in (int, float):
                raise TypeError(f"{fn.__module__}.{fn.__name__}: parameter {p.name} needs a number")
            out[p.name] = p.default
    return MappingProxyType(out)


@dataclass(frozen=True)
class Planner:
    """A registered planner: its function, the name tables print, and its parameters."""

    plan: Callable[..., np.ndarray]
    label: str
    params: Mapping[str, Number] = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", _keyword_defaults(self.plan))

    @property
    def doc(self) -> str:
        """The first line of the planner's module docstring, for help texts."""
        return (inspect.getdoc(inspect.getmodule(self.plan)) or "").partition("\n")[0]

    def describe(self) -> str:
        """Its parameters with their defaults, e.g. 'alpha=0.5, iter_max=20' ('none')."""
        return ", ".join(f"{k}={v:g}" for k, v in self.params.items()) or "none"

    def bind(self, pairs: Iterable[tuple[str, float]]) -> dict[str, Number]:
        """Every parameter's value: the defaults overridden by `pairs` (a later pair wins).

        Raises ValueError naming the parameter and the known ones on an unknown name, a value that
        is not a finite number, or a non-integer for an integer parameter.
        """
        values = dict(self.params)
        for name, value in pairs:
            problem = self._problem(name, value)
            if problem:
                raise ValueError(f"{problem} (parameters: {self.describe()})")
            values[name] = type(self.params[name])(value)
        return values

    def _problem(self, name: str, value: float) -> str | None:
        if name not in self.params:
            return f"no parameter {name!r}"
        if not math.isfinite(value):
            return f"parameter {name}={value:g} must be finite"
        if isinstance(self.params[name], int) and not float(value).is_integer():
            return f"parameter {name}={value:g} must be an integer"
        return None

    def __call__(
        self, graph: ConnectivityGraph, start: int | None = None, **params: Number
    ) -> np.ndarray:
        return self.plan(graph, start, **params)


PLANNERS: dict[str, Planner] = {
    "dfs": Planner(dfs.plan, "DFS"),
    "greedy": Planner(greedy.plan, "greedy"),
    "aca": Planner(aca.plan, "ACA"),
    "best": Planner(best.plan, "best"),
}
