"""The approach at the bottom of the descent, swept backwards from the threshold.

With an aircraft's configuration data (:mod:`perfbox.aircraft.configuration`) a
descent ends on the runway threshold, forwards:

1. ``approach_decel``: the level idle deceleration at the approach altitude
   (``approach_alt_agl_ft`` above the destination, or a route's final-approach
   fix) from the descent's low CAS to the approach speed, the flaps and gear
   extended by the aircraft's schedule as the speed allows;
2. ``final``: the final approach on a fixed air-relative path,
   ``approach_path_deg`` (3°) down, at the approach speed V_ref + margin of the
   landing mass (flaps 45, gear down) to the threshold's elevation: thrust the
   unknown; where idle thrust is still too much the speedbrakes take the rest,
   at idle, and the history shows their deflection.

Swept, as the rest of the descent, from the bottom up: the final from the
threshold (its state known: the landing mass at the destination's distance)
up to the approach altitude, then the deceleration from the approach speed up.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox.flight.descent import ApproachDecel, PathDescent, Seed, end_cas, warm_start
from perfbox.flight.segments import NodeStates
from perfbox.flight.state import Scenarios
from perfbox.flight.sweep import SweptSegment, sweep
from perfbox.units import DEG, KT

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

APPROACH_STEP_FACTOR = 2.5
"""CAS spacing of the approach deceleration, in acceleration steps (5 kt by default): its
rates are smooth within each configuration, and a node sits on every schedule speed."""


def configurations(seq: Any) -> Any:
    """The configuration data of the flight's aircraft (None: none, or a database)."""
    return getattr(getattr(seq.model, "aircraft", None), "configurations", None)


def approach_speed(configs: Any, mass_kg: FloatArray) -> FloatArray:
    """The final approach speed [m/s]: V_ref (1.23 V_S1g, landing flaps, gear down) of the
    landing mass plus the aircraft's approach margin."""
    return np.asarray(configs.approach_speed_kt(mass_kg, configs.landing_flap_deg),
                      dtype=float) * KT


def approach_backward(seq: Any, scenarios: Scenarios, idx: IntArray, bottom: NodeStates,
                      plan: Any, low: FloatArray,
                      guess: list[Seed | None] | None = None
                      ) -> tuple[list[SweptSegment], NodeStates, FloatArray,
                                 npt.NDArray[np.object_]]:
    """Sweep the final and the approach deceleration of ``idx`` up from the threshold.

    ``low`` is the CAS [m/s] the deceleration starts from (forwards); ``guess``, the
    burnt mass of an earlier sweep of each of the two (a warm start). Returns the
    swept segments (bottom-up), the state and CAS at the approach altitude and per
    row the first failure ('' if none).
    """
    configs = configurations(seq)
    st = seq.steps
    m = idx.size
    reason = np.full(m, "", dtype=object)
    v_app = approach_speed(configs, bottom.mass)
    landing = float(configs.landing_flap_deg)
    final = PathDescent(label="final", on_mach=False, speed=v_app, end=plan.faf[idx],
                        step=st.climb, residual_roc=0.0, breaks=st.altitude_nodes,
                        gamma=-plan.glide_deg[idx] * DEG, flap_deg=np.full(m, landing),
                        gear_down=np.ones(m, dtype=bool),
                        speedbrake_max_deg=float(configs.speedbrake_max_deg))
    swept = []
    g = [None, None] if guess is None else guess
    sw = sweep(final, seq.model, scenarios, idx, bottom, bottom.h, integrator=st.integrator,
               **warm_start(final, bottom.h, bottom.x, g[0]),
               max_passes=st.picard_passes)
    swept.append(sw)
    bad = sw.stopped != ""
    reason[bad] = sw.reason[bad]
    state = sw.end()
    cas = v_app
    dec = ApproachDecel(label="approach_decel", target=np.maximum(low, v_app),
                        vs=np.zeros(m), dvdt=np.zeros(m), by_dvdt=False,
                        step=APPROACH_STEP_FACTOR * st.accel,
                        configs=configs)
    sw = sweep(dec, seq.model, scenarios, idx, state, cas, integrator=st.integrator,
               **warm_start(dec, cas, state.x, g[1]), max_passes=st.picard_passes)
    swept.append(sw)
    bad = (sw.stopped != "") & (reason == "")
    reason[bad] = sw.reason[bad]
    return swept, sw.end(), end_cas(sw, cas), reason
