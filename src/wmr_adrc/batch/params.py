"""The varied parameters of a study: grids (``values``, ``range``) and random draws (``uniform``, ``normal``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wmr_adrc.batch.overrides import parse_key
from wmr_adrc.errors import ConfigError
from wmr_adrc.simulation.metrics import METRIC_KEYS, TAU_KEYS
from wmr_adrc.validation import number

KINDS = ("values", "range", "uniform", "normal")
RANDOM_KINDS = ("uniform", "normal")
#: columns of the results table that a parameter name may not take
RESERVED = ("run", "variant", "sample", "controller", "status", "t_fail", "error", *METRIC_KEYS, *TAU_KEYS)


@dataclass(frozen=True)
class Param:
    """One varied parameter: its column name, the keys it sets and how it varies.

    kind : "values" | "range" (grids) or "uniform" | "normal" (random, ``spec`` = (a, b)).
    values : the grid values (``range`` expanded), empty for random parameters.
    """

    name: str
    keys: tuple[str, ...]
    kind: str
    values: tuple = ()
    spec: tuple[float, float] = (0.0, 0.0)

    @property
    def random(self) -> bool:
        return self.kind in RANDOM_KINDS

    @property
    def numeric(self) -> bool:
        return self.random or all(isinstance(v, int | float) and not isinstance(v, bool) for v in self.values)


def parse_param(i: int, d: dict, where: str) -> Param:
    if not isinstance(d, dict):
        raise ConfigError(f"{where}param[{i}]: must be a table ([[param]])")
    allowed = ("name", "key", "keys", *KINDS)
    for k in d:
        if k not in allowed:
            raise ConfigError(f"{where}param[{i}].{k}: unknown key (allowed: {', '.join(allowed)})")
    if ("key" in d) == ("keys" in d):
        raise ConfigError(f'{where}param[{i}]: give exactly one of key = "..." or keys = [...]')
    keys = [d["key"]] if "key" in d else d["keys"]
    if not isinstance(keys, list) or not keys or not all(isinstance(k, str) for k in keys):
        raise ConfigError(f"{where}param[{i}].keys: must be a non-empty list of dotted keys")
    for k in keys:
        try:
            parse_key(k)
        except ConfigError as exc:
            raise ConfigError(f"{where}param[{i}].keys: {exc}") from None
    name = d.get("name", keys[0])
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{where}param[{i}].name: must be a non-empty string")
    if name in RESERVED:
        raise ConfigError(f"{where}param[{i}].name: {name!r} is a column of the results; choose another name")
    kinds = [k for k in KINDS if k in d]
    if len(kinds) != 1:
        raise ConfigError(f"{where}param {name}: give exactly one of {', '.join(KINDS)}")
    kind = kinds[0]
    val = d[kind]
    key = f"{where}param {name}.{kind}"
    if kind == "values":
        if not isinstance(val, list) or not val:
            raise ConfigError(f"{key}: must be a non-empty list")
        return Param(name, tuple(keys), kind, tuple(val))
    if kind == "range":
        if not isinstance(val, list) or len(val) != 3:
            raise ConfigError(f"{key}: must be [start, stop, num], got {val!r}")
        a, b = number(f"{key}[0]", val[0]), number(f"{key}[1]", val[1])
        n = val[2]
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ConfigError(f"{key}[2]: num must be an integer >= 1, got {n!r}")
        return Param(name, tuple(keys), kind, tuple(float(x) for x in np.linspace(a, b, n)))
    if not isinstance(val, list) or len(val) != 2:
        raise ConfigError(f"{key}: must be [{'low, high' if kind == 'uniform' else 'mean, std'}], got {val!r}")
    a, b = number(f"{key}[0]", val[0]), number(f"{key}[1]", val[1])
    if kind == "uniform" and not b >= a:
        raise ConfigError(f"{key}: high must be >= low, got {val!r}")
    if kind == "normal" and b < 0:
        raise ConfigError(f"{key}: std must be >= 0, got {val!r}")
    return Param(name, tuple(keys), kind, (), (a, b))


__all__ = ["KINDS", "RANDOM_KINDS", "RESERVED", "Param", "parse_param"]
