"""Frequency analysis of one flat channel under FBADRC, sampled exactly as it runs.

The model
---------
After the decoupling (16), each flat channel of the robot without slip is exactly

    p' = w + Delta(t),   w' = nu + a(t),   y_k = p(kT) + n_k

where p is the flat output (x or y), w the nominal velocity ``v cos(theta)`` (or
``v sin``), Delta the wind entering p' directly (24), a an acceleration disturbance and
n the measurement noise. The lumped disturbance of (33) is ``tau = a + Delta'``: a wind
Delta is the same as the acceleration disturbance ``a = Delta'`` (with ``w~ = w + Delta``
the loop is identical), so a constant wind offset contributes nothing in steady state,
a wind slope c is a constant tau = c, and a wind sinusoid ``A sin(w t)`` is a tau of
amplitude ``A w``. Slip (25) adds ``(S - I) nu`` and ``mu_w v^2`` terms to tau that
depend on the loop itself; this model does not contain them (see ``docs/analysis.md``).

The loop is the one the compiled laws run: nu held over each sample (ZOH), the
observer recursion of :mod:`wmr_adrc.observers` with its own ``(P, q, Phi, g_nu, g_y,
tau_out)`` (any kind, form and order), and the FBADRC law (45)-(46) with zero reference
(the channel is linear, so errors about any reference obey the same equations):

    zhat_k  = P z_k + q y_k
    nu_k    = -(lambda_1 zhat_1 + lambda_2 zhat_2 + tau_out . zhat)          (45)-(46)
    z_{k+1} = Phi z_k + g_nu nu_k + g_y y_k
    x_{k+1} = Ad x_k + Bd nu_k + d_k        (x = [p, w], exact ZOH of the double integrator)

The disturbance is continuous: a sinusoid ``e^{j w t}`` entering the plant along b adds
``d_k = Gamma(w) e^{j w k T}`` with ``Gamma(w) = int_0^T exp(A (T - s)) b e^{j w s} ds``
(exact, no hold approximation). The discrete closed loop is a ``control.StateSpace``
with ``dt = T`` whose inputs are the two plant-state increments and the noise; its
frequency response (python-control) times Gamma(w) gives the sampled steady state.

Modules: :mod:`~wmr_adrc.analysis.frequency.loop` (the loop model and its matrices),
:mod:`~wmr_adrc.analysis.frequency.response` (frequency responses),
:mod:`~wmr_adrc.analysis.frequency.prediction` (steady-state prediction),
:mod:`~wmr_adrc.analysis.frequency.caveats` (where a scenario leaves the model).

Transfer functions returned (complex, per frequency): ``tau_hat/tau``, ``estimate
error/tau`` ``= tau_hat/tau - 1``, ``error/tau`` (position error e = p_d - p),
``error/wind`` (Delta entering p'), ``nu/noise`` and ``error/noise``.

python-control is the ``analysis`` extra: ``pip install "wmr-adrc[analysis]"``.
"""

from wmr_adrc.extras import require

require("control", "the frequency analysis (wmr_adrc.analysis.frequency)")  # before the modules below import it

from wmr_adrc.analysis.frequency.caveats import min_speed_along_reference, model_caveats  # noqa: E402
from wmr_adrc.analysis.frequency.loop import (  # noqa: E402
    CHANNEL_INPUTS,
    CHANNEL_OUTPUTS,
    ChannelLoop,
    channel_loop,
    loop_from_scenario,
)
from wmr_adrc.analysis.frequency.prediction import (  # noqa: E402
    AxisPrediction,
    SteadyStatePrediction,
    fit_sinusoids,
    metric_times,
    predict,
    predict_axis,
    predict_scenario,
)
from wmr_adrc.analysis.frequency.response import (  # noqa: E402
    ChannelResponse,
    channel_response,
    continuous_estimate_system,
    default_omega,
    sample_entry,
)

__all__ = [
    "CHANNEL_INPUTS",
    "CHANNEL_OUTPUTS",
    "AxisPrediction",
    "ChannelLoop",
    "ChannelResponse",
    "SteadyStatePrediction",
    "channel_loop",
    "channel_response",
    "continuous_estimate_system",
    "default_omega",
    "fit_sinusoids",
    "loop_from_scenario",
    "metric_times",
    "min_speed_along_reference",
    "model_caveats",
    "predict",
    "predict_axis",
    "predict_scenario",
    "sample_entry",
]
