"""Scenario files (TOML): the whole description of one simulation study.

A scenario is a frozen :class:`Scenario` built from a TOML table. Every key is checked:
an unknown key, a wrong type or an impossible value raises
:class:`~wmr_adrc.errors.ConfigError` with one line naming the key, e.g.
``gains.observer_bandwidth: must be > 0, got -1``.

Top-level keys: ``name``, ``duration`` [s], ``dt`` [s] (plant RK4 step),
``sample_time`` [s] (controller period, a whole multiple of dt, default dt),
``controllers`` (list of ``fbtc``, ``fsmc``, ``fbadrc``). Sections: ``[robot]``,
``[initial]``, ``[slip]``, ``[disturbance.x]``, ``[disturbance.y]``, ``[reference]``,
``[gains]``, ``[observer]``, ``[metrics]``, ``[actuator]``, ``[sensor]``; see each
dataclass for its keys.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from wmr_adrc.controllers.laws import CONTROLLER_KINDS
from wmr_adrc.errors import ConfigError, TrajectoryError, WmrAdrcError
from wmr_adrc.flatness.transform import SINGULARITY_MODES
from wmr_adrc.observers.eso import OBSERVER_FORMS
from wmr_adrc.observers.extended import OBSERVER_KINDS, observer_for
from wmr_adrc.robot.params import RobotParams, SlipParams
from wmr_adrc.robot.signals import Signal
from wmr_adrc.trajectories import Reference, hermite_reference
from wmr_adrc.trajectories.polynomial import PolynomialReference
from wmr_adrc.validation import number

BUILTIN = ("paper", "paper-hermite")


# ------------------------------------------------------------------ value checks
def number_list(key: str, value, length: int | None = None) -> list[float]:
    if not isinstance(value, list):
        raise ConfigError(f"{key}: must be a list of numbers, got {value!r}")
    out = [number(f"{key}[{i}]", v) for i, v in enumerate(value)]
    if length is not None and len(out) != length:
        raise ConfigError(f"{key}: must have {length} numbers, got {len(out)}")
    return out


def string(key: str, value, choices=None) -> str:
    if not isinstance(value, str):
        raise ConfigError(f"{key}: must be a string, got {value!r}")
    if choices is not None and value not in choices:
        raise ConfigError(f"{key}: must be one of {', '.join(choices)}, got {value!r}")
    return value


def boolean(key: str, value) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(f"{key}: must be true or false, got {value!r}")
    return value


def integer(key: str, value, *, minimum: int = 0) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{key}: must be a whole number, got {value!r}")
    if value < minimum:
        raise ConfigError(f"{key}: must be >= {minimum}, got {value!r}")
    return value


def table(key: str, value) -> dict:
    if not isinstance(value, dict):
        raise ConfigError(f"{key}: must be a table, got {value!r}")
    return value


def check_keys(prefix: str, d: dict, allowed) -> None:
    for k in d:
        if k not in allowed:
            where = f"{prefix}.{k}" if prefix else k
            raise ConfigError(f"{where}: unknown key (allowed: {', '.join(sorted(allowed))})")


# ------------------------------------------------------------------ sections
@dataclass(frozen=True)
class Initial:
    """``[initial]``: the robot's true start. Omitted keys start on the reference.

    x, y [m]; theta_deg [deg]; v [m/s] the dynamic-extension state at t = 0
    (default: the reference speed at t = 0, (11)).
    """

    x: float | None = None
    y: float | None = None
    theta_deg: float | None = None
    v: float | None = None


@dataclass(frozen=True)
class Gains:
    """``[gains]``: controller and observer tuning (defaults: Section 5).

    damping : xi of (20)-(21).
    controller_bandwidth : gamma_c [rad/s], (22): lambda_1 = gamma_c^2, lambda_2 = 2 xi gamma_c.
    observer_bandwidth : Gamma_o [rad/s], (41).
    smc_beta, smc_k : beta and k of the FSMC (57)-(59).
    smc_boundary : gamma_s of sigma/(|sigma| + gamma_s); 0 (default) uses sign(), as (59).
    v_min : floor [m/s] on |v| in B_r^-1 (B_r (15) is singular at v = 0).
    singularity : "floor" (|v| replaced by max(|v|, v_min)) or "damped"
        (1/v replaced by v/(v^2 + v_min^2)); see :func:`wmr_adrc.flatness.decouple`.
    """

    damping: float = 1.0
    controller_bandwidth: float = 2.0
    observer_bandwidth: float = 6.0
    smc_beta: float = 5.0
    smc_k: float = 10.0
    smc_boundary: float = 0.0
    v_min: float = 0.05
    singularity: str = "floor"

    @property
    def lambdas(self) -> tuple[float, float]:
        """(lambda_1, lambda_2) of (22)."""
        g = self.controller_bandwidth
        return g * g, 2.0 * self.damping * g


@dataclass(frozen=True)
class ObserverSpec:
    """``[observer]``: which observer FBADRC uses, and its sampled form.

    form : "current" (default), "predictive", "euler" (leso/gpi only).
    kind : "leso" (default, the paper's ESO (35)), "gpi" (disturbance modelled as a
        polynomial of ``degree``), "resonant" (offset, or polynomial of ``degree``, plus
        sinusoids at ``frequency``); see :mod:`wmr_adrc.observers.extended`.
    degree : polynomial degree of the disturbance model (leso: 0; gpi: >= 1, default 1).
    frequency : resonant frequencies [rad/s] (a number or a list; resonant only).
    half_gain : Herbst's half-gain tuning for noisy sensors (default false; leso only):
        the observer poles of the bandwidth tuning are replaced by those of half its
        gains, see :func:`wmr_adrc.observers.eso.half_gain_poles`.
    """

    form: str = "current"
    kind: str = "leso"
    degree: int = 0
    frequency: tuple[float, ...] = ()
    half_gain: bool = False


def _integer(key: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{key}: must be an integer, got {value!r}")
    return value


_OBSERVER_CHECKS = {
    "form": lambda k, v: string(k, v, OBSERVER_FORMS),
    "kind": lambda k, v: string(k, v, OBSERVER_KINDS),
    "degree": _integer,
    "frequency": lambda k, v: tuple(number_list(k, list(v)) if isinstance(v, list | tuple) else [number(k, v)]),
    "half_gain": lambda k, v: boolean(k, v),
}


def _check_observer(spec: ObserverSpec, bandwidth: float, sample_time: float) -> None:
    """Design the observer (memoised) so an impossible combination fails at load time."""
    if spec.form == "euler" and spec.kind == "resonant":
        raise ConfigError("observer.form: 'euler' is not available for kind 'resonant'; use 'current'")
    observer_for(spec, bandwidth, sample_time)  # refuses euler where w_o T >= 2


@dataclass(frozen=True)
class ActuatorSpec:
    """``[actuator]``: limits of the one actuator stage shared by all controllers.

    Absent keys are unlimited. See :func:`wmr_adrc.controllers.laws.actuator_stage`.

    max_wheel_speed : |omega_r|, |omega_l| bound [rad/s].
    max_wheel_accel : bound on each wheel's speed change per sample / sample_time [rad/s^2].
    max_v : |v| bound [m/s].
    max_w : |w| bound [rad/s].
    anti_windup : true (default): the ESO and the speed integrator see the limited
        command. false feeds the ESO the requested, unlimited command (for comparison).
    """

    max_wheel_speed: float | None = None
    max_wheel_accel: float | None = None
    max_v: float | None = None
    max_w: float | None = None
    anti_windup: bool = True

    @property
    def limited(self) -> bool:
        return any(x is not None for x in (self.max_wheel_speed, self.max_wheel_accel, self.max_v, self.max_w))


@dataclass(frozen=True)
class SensorSpec:
    """``[sensor]``: what the simulated controller measures (default: the true pose).

    noise_xy : standard deviation [m] of the Gaussian noise on measured x and y.
    noise_theta_deg : standard deviation [deg] of the noise on the measured heading.
    delay_samples : whole controller samples between taking and using a measurement.
    measurement_period : period [s] of new measurements, a whole multiple of
        sample_time (default: sample_time); the last one is held in between.
    seed : seed of numpy's Generator for the noise (the run is reproducible from it).
    """

    noise_xy: float = 0.0
    noise_theta_deg: float = 0.0
    delay_samples: int = 0
    measurement_period: float | None = None
    seed: int = 0


@dataclass(frozen=True)
class MetricsSpec:
    """``[metrics]``: ``after`` [s], the transient excluded from the ``*_after`` metrics."""

    after: float = 2.0


@dataclass(frozen=True)
class Scenario:
    """A complete simulation scenario. Build with :func:`load_scenario` or :func:`scenario_from_dict`."""

    name: str
    duration: float
    dt: float
    sample_time: float
    controllers: tuple[str, ...]
    robot: RobotParams
    initial: Initial
    slip: SlipParams
    disturbance_x: Signal
    disturbance_y: Signal
    reference_table: dict = field(repr=False)
    gains: Gains
    observer: ObserverSpec
    metrics: MetricsSpec
    base_dir: Path = field(default=Path("."), repr=False, compare=False)
    actuator: ActuatorSpec = field(default_factory=ActuatorSpec)
    sensor: SensorSpec = field(default_factory=SensorSpec)
    _reference: Reference | None = field(default=None, repr=False, compare=False)

    @property
    def reference(self) -> Reference:
        """The reference trajectory (built once, on first use)."""
        if self._reference is None:
            ref = build_reference(self.reference_table, self.duration, self.base_dir, self.robot)
            object.__setattr__(self, "_reference", ref)
        return self._reference

    @property
    def n_samples(self) -> int:
        """Controller samples in [0, duration], both ends included."""
        return int(round(self.duration / self.sample_time)) + 1

    @property
    def substeps(self) -> int:
        return int(round(self.sample_time / self.dt))

    def to_dict(self) -> dict:
        return scenario_to_dict(self)

    def replace(self, **changes) -> Scenario:
        """A copy with top-level fields replaced (validated again)."""
        d = scenario_to_dict(self)
        d.update(changes)
        return scenario_from_dict(d, self.base_dir)


def _section(key: str, d: dict, cls, checks: dict):
    d = table(key, d)
    names = [f.name for f in dataclasses.fields(cls)]
    check_keys(key, d, names)
    kwargs = {}
    for name, val in d.items():
        kwargs[name] = checks[name](f"{key}.{name}", val)
    return cls(**kwargs)


def _signal(key: str, d: dict) -> Signal:
    d = table(key, d)
    check_keys(key, d, ("offset", "slope", "amplitude", "frequency", "phase"))
    offset = number(f"{key}.offset", d.get("offset", 0.0))
    slope = number(f"{key}.slope", d.get("slope", 0.0))
    parts = {}
    for k in ("amplitude", "frequency", "phase"):
        v = d.get(k, 0.0)
        parts[k] = number_list(f"{key}.{k}", v) if isinstance(v, list) else [number(f"{key}.{k}", v)]
    n = max(len(p) for p in parts.values())
    for k, p in parts.items():
        if len(p) == 1 and n > 1:
            parts[k] = p * n
        elif len(p) != n:
            raise ConfigError(f"{key}.{k}: has {len(p)} values, the other sinusoid lists have {n}")
    sins = tuple((a, f, ph) for a, f, ph in zip(parts["amplitude"], parts["frequency"], parts["phase"]) if a != 0.0)
    return Signal(offset=offset, slope=slope, sinusoids=sins)


def _signal_to_dict(s: Signal) -> dict:
    d: dict[str, Any] = {"offset": s.offset}
    if s.slope:
        d["slope"] = s.slope
    if len(s.sinusoids) == 0:
        d.update(amplitude=0.0, frequency=0.0, phase=0.0)
    elif len(s.sinusoids) == 1:
        a, f, p = s.sinusoids[0]
        d.update(amplitude=a, frequency=f, phase=p)
    else:
        d.update(
            amplitude=[a for a, _, _ in s.sinusoids],
            frequency=[f for _, f, _ in s.sinusoids],
            phase=[p for _, _, p in s.sinusoids],
        )
    return d


def _pose(key: str, value) -> tuple[float, float, float]:
    x, y, th = number_list(key, value, 3)
    return x, y, math.radians(th)


#: planned references by their problem: planning is deterministic, and a study builds
#: thousands of scenario variants that share one reference (bounded, oldest dropped)
_PLANNED: dict[str, Reference] = {}
_PLANNED_MAX = 32


def build_reference(d: dict, duration: float, base_dir: Path = Path("."), robot: RobotParams | None = None):
    """Build the reference from a ``[reference]`` table.

    ``kind = "polynomial"``: ``x``, ``y`` coefficient lists (ascending powers), optional
    ``duration``. ``kind = "hermite"``: ``start``, ``goal`` = ``[x, y, theta_deg]``,
    ``start_speed``, ``goal_speed`` [m/s] (> 0), optional ``duration`` (default: the
    scenario's). ``kind = "optimal"`` / ``"spline"``: see
    :func:`wmr_adrc.trajectories.optimal.reference_from_config`.
    """
    d = table("reference", d)
    kind = string("reference.kind", d.get("kind", "hermite"), ("polynomial", "hermite", "optimal", "spline"))
    try:
        if kind == "polynomial":
            check_keys("reference", d, ("kind", "x", "y", "duration"))
            for k in ("x", "y"):
                if k not in d:
                    raise ConfigError(f"reference.{k}: missing (polynomial coefficients, ascending powers)")
            T = number("reference.duration", d.get("duration", duration), positive=True)
            return PolynomialReference(number_list("reference.x", d["x"]), number_list("reference.y", d["y"]), T)
        if kind == "hermite":
            check_keys("reference", d, ("kind", "start", "goal", "start_speed", "goal_speed", "duration"))
            for k in ("start", "goal", "start_speed", "goal_speed"):
                if k not in d:
                    raise ConfigError(f"reference.{k}: missing (hermite needs start, goal, start_speed, goal_speed)")
            T = number("reference.duration", d.get("duration", duration), positive=True)
            return hermite_reference(
                _pose("reference.start", d["start"]),
                _pose("reference.goal", d["goal"]),
                number("reference.start_speed", d["start_speed"], positive=True),
                number("reference.goal_speed", d["goal_speed"], positive=True),
                T,
            )
        from wmr_adrc.scenario.planning_io import reference_from_config  # issue 3 planner

        robot = robot or RobotParams()
        if kind == "spline" or "file" in d:  # a saved spline: read it (it may change on disk)
            return reference_from_config(d, duration, base_dir, robot)
        key = json.dumps([d, duration, robot.wheel_radius, robot.half_track], sort_keys=True, default=str)
        if key not in _PLANNED:
            if len(_PLANNED) >= _PLANNED_MAX:
                _PLANNED.pop(next(iter(_PLANNED)))
            _PLANNED[key] = reference_from_config(d, duration, base_dir, robot)
        return _PLANNED[key]
    except TrajectoryError as exc:
        raise ConfigError(str(exc)) from None


_GAIN_CHECKS = {
    "damping": lambda k, v: number(k, v, positive=True),
    "controller_bandwidth": lambda k, v: number(k, v, positive=True),
    "observer_bandwidth": lambda k, v: number(k, v, positive=True),
    "smc_beta": lambda k, v: number(k, v, positive=True),
    "smc_k": lambda k, v: number(k, v, nonneg=True),
    "smc_boundary": lambda k, v: number(k, v, nonneg=True),
    "v_min": lambda k, v: number(k, v, positive=True),
    "singularity": lambda k, v: string(k, v, tuple(SINGULARITY_MODES)),
}

TOP_KEYS = (
    "name", "duration", "dt", "sample_time", "controllers", "robot", "initial", "slip",
    "disturbance", "reference", "gains", "observer", "metrics", "actuator", "sensor",
)  # fmt: skip

_ACTUATOR_CHECKS = {
    "max_wheel_speed": lambda k, v: number(k, v, positive=True),
    "max_wheel_accel": lambda k, v: number(k, v, positive=True),
    "max_v": lambda k, v: number(k, v, positive=True),
    "max_w": lambda k, v: number(k, v, positive=True),
    "anti_windup": boolean,
}
_SENSOR_CHECKS = {
    "noise_xy": lambda k, v: number(k, v, nonneg=True),
    "noise_theta_deg": lambda k, v: number(k, v, nonneg=True),
    "delay_samples": integer,
    "measurement_period": lambda k, v: number(k, v, positive=True),
    "seed": integer,
}


def scenario_from_dict(d: dict, base_dir: Path | str = Path("."), *, reference: Reference | None = None) -> Scenario:
    """Validate a parsed TOML table and build the :class:`Scenario`.

    ``reference``: the already-built reference of ``d["reference"]`` (and this duration),
    used instead of building it again (the batch engine shares one between variants).
    """
    d = table("scenario", d)
    check_keys("", d, TOP_KEYS)
    name = string("name", d.get("name", "scenario"))
    duration = number("duration", d.get("duration", 10.0), positive=True)
    dt = number("dt", d.get("dt", 0.001), positive=True)
    sample_time = number("sample_time", d.get("sample_time", dt), positive=True)
    ratio = sample_time / dt
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
        raise ConfigError(f"sample_time: must be a whole multiple of dt = {dt:g}, got {sample_time:g}")
    if sample_time > duration:
        raise ConfigError(f"sample_time: must not exceed duration = {duration:g}, got {sample_time:g}")
    ctrls = d.get("controllers", list(CONTROLLER_KINDS))
    if not isinstance(ctrls, list) or not ctrls:
        raise ConfigError(f"controllers: must be a non-empty list of {', '.join(CONTROLLER_KINDS)}")
    for c in ctrls:
        string("controllers", c, tuple(CONTROLLER_KINDS))
    if len(set(ctrls)) != len(ctrls):
        raise ConfigError(f"controllers: listed twice in {ctrls!r}")
    try:
        robot = _section("robot", d.get("robot", {}), RobotParams, {k: number for k in ("wheel_radius", "half_track")})
        slip = _section("slip", d.get("slip", {}), SlipParams, {k: number for k in ("mu_t", "mu_s", "mu_w")})
    except WmrAdrcError:
        raise
    except ValueError as exc:  # pragma: no cover - dataclass checks raise ConfigError already
        raise ConfigError(str(exc)) from None
    initial = _section("initial", d.get("initial", {}), Initial, {k: number for k in ("x", "y", "theta_deg", "v")})
    dist = table("disturbance", d.get("disturbance", {}))
    check_keys("disturbance", dist, ("x", "y"))
    dx = _signal("disturbance.x", dist.get("x", {}))
    dy = _signal("disturbance.y", dist.get("y", {}))
    gains = _section("gains", d.get("gains", {}), Gains, _GAIN_CHECKS)
    observer = _section("observer", d.get("observer", {}), ObserverSpec, _OBSERVER_CHECKS)
    if observer.kind == "gpi" and "degree" not in d.get("observer", {}):
        observer = dataclasses.replace(observer, degree=1)
    _check_observer(observer, gains.observer_bandwidth, sample_time)
    metrics = _section("metrics", d.get("metrics", {}), MetricsSpec, {"after": lambda k, v: number(k, v, nonneg=True)})
    if metrics.after >= duration:
        raise ConfigError(f"metrics.after: must be < duration = {duration:g}, got {metrics.after:g}")
    actuator = _section("actuator", d.get("actuator", {}), ActuatorSpec, _ACTUATOR_CHECKS)
    sensor = _section("sensor", d.get("sensor", {}), SensorSpec, _SENSOR_CHECKS)
    if sensor.measurement_period is not None:
        ratio = sensor.measurement_period / sample_time
        if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
            raise ConfigError(f"sensor.measurement_period: must be a whole multiple of sample_time = "
                              f"{sample_time:g}, got {sensor.measurement_period:g}")  # fmt: skip
    ref_table = dict(table("reference", d.get("reference", {})))
    if not ref_table:
        raise ConfigError("reference: missing (a [reference] table with kind = polynomial, hermite or optimal)")
    s = Scenario(
        name=name, duration=duration, dt=dt, sample_time=sample_time, controllers=tuple(ctrls),
        robot=robot, initial=initial, slip=slip, disturbance_x=dx, disturbance_y=dy,
        reference_table=ref_table, gains=gains, observer=observer, metrics=metrics, base_dir=Path(base_dir),
        actuator=actuator, sensor=sensor, _reference=reference,
    )  # fmt: skip
    ref = s.reference  # build now so reference errors surface at load time
    kind = ref_table.get("kind", "hermite")
    if kind != "polynomial" and ref.duration < duration * (1 - 1e-12):
        # a Hermite or B-spline beyond its end would be an extrapolated end piece, not a plan
        raise ConfigError(f"reference.duration: the reference ends at {ref.duration:g} s, before the scenario's "
                          f"duration = {duration:g} s")  # fmt: skip
    return s


def scenario_to_dict(s: Scenario) -> dict:
    """The scenario as a plain TOML-ready dict (the inverse of :func:`scenario_from_dict`)."""
    init = {k: v for k, v in dataclasses.asdict(s.initial).items() if v is not None}
    return {
        "name": s.name,
        "duration": s.duration,
        "dt": s.dt,
        "sample_time": s.sample_time,
        "controllers": list(s.controllers),
        "robot": dataclasses.asdict(s.robot),
        "initial": init,
        "slip": dataclasses.asdict(s.slip),
        "disturbance": {"x": _signal_to_dict(s.disturbance_x), "y": _signal_to_dict(s.disturbance_y)},
        "reference": dict(s.reference_table),
        "gains": dataclasses.asdict(s.gains),
        "observer": dataclasses.asdict(s.observer),
        "metrics": dataclasses.asdict(s.metrics),
        "actuator": {k: v for k, v in dataclasses.asdict(s.actuator).items() if v is not None},
        "sensor": {k: v for k, v in dataclasses.asdict(s.sensor).items() if v is not None},
    }


def builtin_path(name: str) -> Path:
    return Path(str(resources.files("wmr_adrc.scenario") / "builtin" / f"{name}.toml"))


def load_scenario(source: str | Path) -> Scenario:
    """Load a built-in scenario by name (``"paper"``) or a TOML file by path."""
    data, path = read_scenario_table(source)
    return scenario_from_dict(data, path.parent)


def read_scenario_table(source: str | Path) -> tuple[dict, Path]:
    """The parsed TOML table of a built-in name or file (``name`` defaulted), and its path."""
    src = str(source)
    if src in BUILTIN:
        path = builtin_path(src)
    else:
        path = Path(src)
        if not path.exists():
            raise ConfigError(f"{src}: no such scenario file (built-in scenarios: {', '.join(BUILTIN)})")
    return read_toml(path), path


def read_toml(path: Path) -> dict:
    """A TOML file as a dict, ``name`` defaulting to the file's stem; one-line ConfigError otherwise."""
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML: {exc}") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror}") from None
    if "name" not in data:
        data["name"] = path.stem
    return data


# ------------------------------------------------------------------ TOML output
def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float | np.floating):
        return repr(float(v)) if isinstance(v, float | np.floating) else str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")


def to_toml(d: dict, prefix: str = "") -> str:
    """Write a nested dict (tables, arrays of tables, scalars, lists) as TOML."""
    lines = [f"{k} = {_fmt(v)}" for k, v in d.items() if not isinstance(v, dict) and not _is_table_list(v)]
    for k, v in d.items():
        name = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):
            if not (v and all(isinstance(x, dict) for x in v.values())):
                lines.append(f"\n[{name}]")
            lines.append(to_toml(v, name))
        elif _is_table_list(v):
            for item in v:
                lines.append(f"\n[[{name}]]")
                lines.append(to_toml(item, name))
    text = "\n".join(x for x in lines if x)
    return text.lstrip("\n") + "\n" if not prefix else text


def _is_table_list(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def scenario_to_toml(s: Scenario) -> str:
    return to_toml(scenario_to_dict(s))
