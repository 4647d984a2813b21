"""Variants as overrides of a base scenario: dotted keys, setting them, the validated base.

Keys are dotted paths into the scenario table (``slip.mu_t``,
``disturbance.x.amplitude``, ``initial.x``, ``gains.observer_bandwidth``,
``reference.goal[1]`` for a list element...).
"""

from __future__ import annotations

import functools
import json
import re
import threading
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from wmr_adrc.errors import ConfigError
from wmr_adrc.scenario.io import scenario_from_dict
from wmr_adrc.settings import Scenario

_SEGMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


@functools.lru_cache(maxsize=4096)
def parse_key(key: str) -> tuple:
    """``"reference.goal[1]"`` -> ``("reference", "goal", 1)``; ConfigError if malformed."""
    if not isinstance(key, str) or not key:
        raise ConfigError(f"param key: must be a dotted scenario key, got {key!r}")
    out: list = []
    for seg in key.split("."):
        m = _SEGMENT.match(seg)
        if not m:
            raise ConfigError(f"{key}: not a dotted scenario key (e.g. slip.mu_t, reference.goal[1])")
        out.append(m.group(1))
        out.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    if out[0] in ("name", "controllers"):
        raise ConfigError(f"{key}: cannot be varied (controllers are the study's `controllers` list)")
    return tuple(out)


def _set_in(d: Any, fresh: set, path: tuple, value: Any, key: str) -> None:
    """Set ``value`` at ``path`` below ``d`` (a container made in this call), copying each
    container on the way the first time it is written: ``fresh`` holds the ids of those
    already copied, so many keys under one table copy it once."""
    last = len(path) - 1
    for i, head in enumerate(path):
        if isinstance(head, int):
            if not isinstance(d, list) or head >= len(d):
                raise ConfigError(f"{key}: index {head} out of range (the scenario's value is {d!r})")
        elif not isinstance(d, dict):
            raise ConfigError(f"{key}: {head!r} is not inside a table (the scenario's value is {d!r})")
        if i == last:
            d[head] = value
            return
        if isinstance(head, str) and head not in d:
            d[head] = {}
            fresh.add(id(d[head]))
        child = d[head]
        if id(child) not in fresh and isinstance(child, dict | list):
            child = d[head] = dict(child) if isinstance(child, dict) else list(child)
            fresh.add(id(child))
        d = child


#: the keys whose change needs the reference rebuilt
REFERENCE_KEYS = ("reference", "duration", "sample_time")

#: building references (the CasADi planner is not thread-safe) happens one at a time
BUILD_LOCK = threading.RLock()
#: per-process cache of validated base scenarios (see :func:`base_scenario`), keyed by the
#: base dict, its directory and, for a reference built in code, the scenario object; at most
#: 8 are kept (oldest dropped); guarded by BUILD_LOCK.
_BASES: dict = {}


def touches_reference(keys: Iterable[str]) -> bool:
    return any(parse_key(k)[0] in REFERENCE_KEYS for k in keys)


def base_scenario(base: dict, base_dir: str | Path, scenario: Scenario | None = None) -> Scenario:
    """The validated Scenario of a base dict, built once per process (``scenario``: register this one)."""
    # a code-built reference (no table in ``base``): only this very object is it
    own = id(scenario) if "reference" not in base and scenario is not None else 0
    key = (json.dumps(base, sort_keys=True, default=repr), str(base_dir), own)
    with BUILD_LOCK:
        s = _BASES.get(key)
        if s is None:
            if len(_BASES) >= 8:
                _BASES.pop(next(iter(_BASES)))
            s = _BASES[key] = scenario if scenario is not None else scenario_from_dict(base, Path(base_dir))
    return s


def apply_overrides(base: dict, overrides: dict) -> dict:
    """``base`` with every ``{dotted key: value}`` of ``overrides`` set."""
    if not overrides:
        return base
    d = dict(base)
    fresh = {id(d)}
    for key, value in overrides.items():
        _set_in(d, fresh, parse_key(key), value, key)
    return d


__all__ = [
    "BUILD_LOCK",
    "REFERENCE_KEYS",
    "apply_overrides",
    "base_scenario",
    "parse_key",
    "touches_reference",
]
