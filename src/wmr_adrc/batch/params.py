"""A study's varied parameters: grids (``values``, ``range``, ``cases``) and random draws (``uniform``, ``normal``).

A parameter sets each of its ``keys`` to its value, times that key's ``scale`` when one
is given (``keys = ["physics.friction", "actuator.max_accel"]``, ``scale = [1.0, 6.87]``:
a traction limit that follows the friction, 0.7 g mu). A ``cases`` parameter names
sets of overrides, and its column holds the case's name::

    [[param]]
    name = "path"
    [param.cases.hermite]           # the base scenario's reference
    [param.cases.circle]            # each key a dotted scenario key; a table replaces the whole table
    reference = { kind = "circle", center = [0.0, 1.5], radius = 1.5, speed = 0.5 }
    initial = {}

A key may be set by two parameters only when the later one is a ``cases`` parameter: the
case's value wins (a "paper settings" case that switches off a limit another parameter sets).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from wmr_adrc.batch.overrides import parse_key
from wmr_adrc.errors import ConfigError
from wmr_adrc.simulation.metrics import METRIC_KEYS, TAU_KEYS
from wmr_adrc.validation import number

KINDS = ("values", "range", "cases", "uniform", "normal")
RANDOM_KINDS = ("uniform", "normal")
#: columns of the results table that a parameter name may not take
RESERVED = ("run", "variant", "sample", "controller", "status", "t_fail", "error", *METRIC_KEYS, *TAU_KEYS)


@dataclass(frozen=True)
class Param:
    """One varied parameter: its column name, the keys it sets and how it varies.

    kind : "values" | "range" (grids) or "uniform" | "normal" (random, ``spec`` = (a, b)).
    values : the grid values (``range`` expanded; for ``cases`` the case names), empty for random parameters.
    scale : per key, the factor its value is set to times (numeric parameters; empty: all 1).
    cases : for ``cases``, ``((name, {dotted key: value}), ...)`` in file order.
    """

    name: str
    keys: tuple[str, ...]
    kind: str
    values: tuple = ()
    spec: tuple[float, float] = (0.0, 0.0)
    scale: tuple[float, ...] = ()
    cases: tuple = ()

    def overrides(self, value: Any) -> dict:
        """``{dotted key: value}`` that this parameter's ``value`` sets."""
        if self.kind == "cases":
            return dict(dict(self.cases)[value])
        if self.scale:
            return {k: value * f for k, f in zip(self.keys, self.scale)}
        return dict.fromkeys(self.keys, value)

    def selects_physics_plant(self) -> bool:
        """Whether some grid value puts a run on the physics plant (``plant.kind`` or a ``plant`` table)."""
        for v in self.values:
            o = self.overrides(v)
            table = o.get("plant")
            if o.get("plant.kind") == "mujoco" or (isinstance(table, dict) and table.get("kind") == "mujoco"):
                return True
        return False

    def to_dict(self) -> dict:
        """Plain data for :meth:`from_dict` (``scale`` and ``cases`` only when given: fingerprints stay)."""
        d = {"name": self.name, "keys": list(self.keys), "kind": self.kind, "values": list(self.values)}
        d["spec"] = list(self.spec)
        if self.scale:
            d["scale"] = list(self.scale)
        if self.cases:
            d["cases"] = [[n, c] for n, c in self.cases]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> Param:
        return cls(
            d["name"],
            tuple(d["keys"]),
            d["kind"],
            tuple(d["values"]),
            tuple(d["spec"]),
            tuple(d.get("scale", ())),
            tuple((n, c) for n, c in d.get("cases", ())),
        )

    @property
    def random(self) -> bool:
        return self.kind in RANDOM_KINDS

    @property
    def numeric(self) -> bool:
        return self.random or all(isinstance(v, int | float) and not isinstance(v, bool) for v in self.values)


def parse_param(i: int, d: dict, where: str) -> Param:
    if not isinstance(d, dict):
        raise ConfigError(f"{where}param[{i}]: must be a table ([[param]])")
    allowed = ("name", "key", "keys", "scale", *KINDS)
    for k in d:
        if k not in allowed:
            raise ConfigError(f"{where}param[{i}].{k}: unknown key (allowed: {', '.join(allowed)})")
    if "cases" in d:
        return _parse_cases(i, d, where)
    if ("key" in d) == ("keys" in d):
        raise ConfigError(f'{where}param[{i}]: give exactly one of key = "..." or keys = [...]')
    keys = [d["key"]] if "key" in d else d["keys"]
    if not isinstance(keys, list) or not keys or not all(isinstance(k, str) for k in keys):
        raise ConfigError(f"{where}param[{i}].keys: must be a non-empty list of dotted keys")
    _check_dotted(keys, f"{where}param[{i}].keys")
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
    scale = _parse_scale(d.get("scale"), keys, f"{where}param {name}.scale")
    if kind == "values":
        if not isinstance(val, list) or not val:
            raise ConfigError(f"{key}: must be a non-empty list")
        if scale and not all(isinstance(v, int | float) and not isinstance(v, bool) for v in val):
            raise ConfigError(f"{where}param {name}.scale: needs numeric values, got {val!r}")
        return Param(name, tuple(keys), kind, tuple(val), scale=scale)
    if kind == "range":
        if not isinstance(val, list) or len(val) != 3:
            raise ConfigError(f"{key}: must be [start, stop, num], got {val!r}")
        a, b = number(f"{key}[0]", val[0]), number(f"{key}[1]", val[1])
        n = val[2]
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ConfigError(f"{key}[2]: num must be an integer >= 1, got {n!r}")
        return Param(name, tuple(keys), kind, tuple(float(x) for x in np.linspace(a, b, n)), scale=scale)
    if not isinstance(val, list) or len(val) != 2:
        raise ConfigError(f"{key}: must be [{'low, high' if kind == 'uniform' else 'mean, std'}], got {val!r}")
    a, b = number(f"{key}[0]", val[0]), number(f"{key}[1]", val[1])
    if kind == "uniform" and not b >= a:
        raise ConfigError(f"{key}: high must be >= low, got {val!r}")
    if kind == "normal" and b < 0:
        raise ConfigError(f"{key}: std must be >= 0, got {val!r}")
    return Param(name, tuple(keys), kind, (), (a, b), scale=scale)


def _check_dotted(keys: list, where: str) -> None:
    for k in keys:
        try:
            parse_key(k)
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None


def _parse_scale(scale, keys: list, where: str) -> tuple[float, ...]:
    if scale is None:
        return ()
    if not isinstance(scale, list) or len(scale) != len(keys):
        raise ConfigError(f"{where}: must be a list of {len(keys)} numbers, one per key, got {scale!r}")
    return tuple(number(f"{where}[{j}]", f) for j, f in enumerate(scale))


def _parse_cases(i: int, d: dict, where: str) -> Param:
    for k in ("key", "keys", "scale", *(k for k in KINDS if k != "cases")):
        if k in d:
            raise ConfigError(f"{where}param[{i}].{k}: a cases parameter takes name and cases only")
    name = d.get("name")
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{where}param[{i}].name: a cases parameter needs a name (its column)")
    if name in RESERVED:
        raise ConfigError(f"{where}param[{i}].name: {name!r} is a column of the results; choose another name")
    cases = d["cases"]
    if not isinstance(cases, dict) or not cases:
        raise ConfigError(f"{where}param {name}.cases: must be a table of named cases ([param.cases.NAME])")
    out, keys = [], []
    for cname, table in cases.items():
        if not isinstance(table, dict):
            raise ConfigError(f"{where}param {name}.cases.{cname}: must be a table of dotted scenario keys")
        _check_dotted(list(table), f"{where}param {name}.cases.{cname}")
        keys += [k for k in table if k not in keys]
        out.append((cname, dict(table)))
    return Param(name, tuple(keys), "cases", tuple(cases), cases=tuple(out))


__all__ = ["KINDS", "RANDOM_KINDS", "RESERVED", "Param", "parse_param"]
