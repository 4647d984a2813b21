"""The real-time controller's state buffer, declared once: header, parts and policy-state fields.

:class:`~wmr_adrc.realtime.controller.RealtimeController` keeps its whole state in ONE
float64 buffer (a header of part offsets, then the parts named in :data:`BUFFER_PARTS`),
so a call of the compiled :func:`~wmr_adrc.realtime.sample.rt_update` passes two arrays
and four floats: numba's per-argument dispatch cost is what dominates a few-microsecond
call. The ``H_*`` constants are header slots, the ``ST_*`` ones indices into the
policy / loop state part ``"st"``.
"""

# ---- buffer layout, declared once: the header holds the observer order n, then the
# offset of each part, in this order. Offsets are small integers, exact in a float64;
# they stay in the one float buffer because a separate int64 header is one more array
# argument per call (numba's dispatch cost is per argument: about +0.08 us a call).
BUFFER_PARTS = ("cp", "cs", "P", "q", "Phi", "gnu", "gy", "tau", "zh", "work", "out", "st", "back", "ref")
_HEAD = {name: 1 + i for i, name in enumerate(BUFFER_PARTS)}  # header slot of each part's offset
H_N = 0
H_CP = _HEAD["cp"]
H_CS = _HEAD["cs"]
H_P = _HEAD["P"]
H_Q = _HEAD["q"]
H_PHI = _HEAD["Phi"]
H_GNU = _HEAD["gnu"]
H_GY = _HEAD["gy"]
H_TAU = _HEAD["tau"]
H_ZH = _HEAD["zh"]
H_WORK = _HEAD["work"]
H_OUT = _HEAD["out"]
H_ST = _HEAD["st"]
H_BACK = _HEAD["back"]
H_REF = _HEAD["ref"]
H_SIZE = 1 + len(BUFFER_PARTS)
# policy / loop state ("st"), declared once: name -> meaning
STATE_FIELDS = {
    "t_prev": "time of the last accepted sample [s] (-inf after reset)",
    "ready": "1 after reset",
    "hold": "1 under the hold policy",
    "theta": "last measured heading used [rad]",
    "held": "held samples since reset",
    "run": "consecutive held calls",
    "t_good": "time of the last good sample [s] (-inf until the first)",
    "ahead": "time of the last refused far-ahead sample (nan: none)",
    "stopping": "1 while a timed-out hold ramps to a stop",
    "gate_run": "consecutive gated samples",
    "off_rate": "samples flagged off_rate since reset",
    "gated": "samples gated since reset",
    "hold_timeout": "[s]",
    "max_gap": "[s]",
    "rate_tol": "relative",
    "gate": "[m], inf = off",
    "stop_acc": "wheel acceleration of the stop ramp [rad/s^2]",
}
_ST = {name: i for i, name in enumerate(STATE_FIELDS)}
ST_TPREV = _ST["t_prev"]
ST_READY = _ST["ready"]
ST_HOLD = _ST["hold"]
ST_THETA = _ST["theta"]
ST_HELD = _ST["held"]
ST_RUN = _ST["run"]
ST_TGOOD = _ST["t_good"]
ST_AHEAD = _ST["ahead"]
ST_STOP = _ST["stopping"]
ST_GATE_RUN = _ST["gate_run"]
ST_OFFRATE = _ST["off_rate"]
ST_GATED = _ST["gated"]
ST_HOLD_TIMEOUT = _ST["hold_timeout"]
ST_MAX_GAP = _ST["max_gap"]
ST_RATE_TOL = _ST["rate_tol"]
ST_GATE = _ST["gate"]
ST_STOP_ACC = _ST["stop_acc"]
ST_SIZE = len(STATE_FIELDS)
