"""The planned descent segments a delayed arrival starts from (perfbox.flight.delay).

Per scenario and per segment of :data:`ARRIVAL` the plan's state at the segment's
start and its end altitude, CAS and time (:data:`LEG_KEYS`), kept from the swept
segments as a batch descends (:meth:`Legs.record`) or read from one flight's
history (:func:`legs_from_history`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import pandas as pd

from perfbox.flight.sweep import SweptSegment
from perfbox.units import DEG, FT, KT

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

ARRIVAL = ("decel_tod", "descent_mach", "descent_cas", "decel_10k", "descent_low",
           "approach_decel", "final")
"""The planned descent segments flown delayed, in flight order."""
LEG_KEYS = ("t0", "x0", "m0", "h0", "cas0", "mach0", "h1", "cas1", "t1", "gamma0")
"""What the delayed flight takes of each planned segment, per scenario (SI)."""


@dataclass
class Legs:
    """The planned descent segments of ``n`` scenarios: per segment of :data:`ARRIVAL`
    the arrays of :data:`LEG_KEYS` (NaN where the scenario's plan has no such segment
    with extent); ``unmodelled`` flags a plan with other descent segments."""

    n: int
    values: dict[str, dict[str, FloatArray]] = field(default_factory=dict)
    unmodelled: BoolArray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    @classmethod
    def empty(cls, n: int) -> Legs:
        return cls(n, {label: {k: np.full(n, np.nan) for k in LEG_KEYS} for label in ARRIVAL},
                   np.zeros(n, dtype=bool))

    def present(self, label: str) -> BoolArray:
        return np.isfinite(self.values[label]["t0"])

    def take(self, rows: IntArray) -> Legs:
        return Legs(rows.size, {label: {k: a[rows] for k, a in leg.items()}
                                for label, leg in self.values.items()}, self.unmodelled[rows])

    def record(self, sw: SweptSegment) -> None:
        """Keep the start and end of a flown (forward) descent segment of ``sw.idx``."""
        label = sw.segment.label
        moved = sw.last > 0
        if not np.any(moved):
            return
        ids = sw.idx[moved]
        if label not in self.values:
            self.unmodelled[ids] = True
            return
        leg = self.values[label]
        r = np.flatnonzero(moved)
        first = (np.cumsum(sw.last + 1) - (sw.last + 1))[r]
        final = first + sw.last[r]
        cas = sw.nodes.condition.cas
        # a segment flown in pieces (a constrained path stops at waypoints) keeps the
        # first piece's start and the last one's end
        new = np.isnan(leg["t0"][ids])
        for key, value in (("t0", sw.y.t[r, 0]), ("x0", sw.y.x[r, 0]), ("m0", sw.y.mass[r, 0]),
                           ("h0", sw.y.h[r, 0]), ("cas0", cas[first]),
                           ("mach0", sw.nodes.condition.mach[first]),
                           ("gamma0", sw.trimmed.gamma[first])):
            leg[key][ids[new]] = value[new]
        for key, value in (("h1", sw.y.h[r, sw.last[r]]), ("cas1", cas[final]),
                           ("t1", sw.y.t[r, sw.last[r]])):
            leg[key][ids] = value


def legs_from_history(history: pd.DataFrame) -> Legs:
    """The planned descent segments of one flight's history (a :class:`FlightResult`'s)."""
    legs = Legs.empty(1)
    labels = history["segment"].to_numpy()
    starts = [i for i in range(labels.size) if i == 0 or labels[i] != labels[i - 1]]
    seen_cruise = False
    for a, b in zip(starts, [*starts[1:], labels.size - 1], strict=True):
        label = str(labels[a])
        if label in ("cruise", "step_climb"):
            seen_cruise = True
            continue
        if not seen_cruise or b <= a:
            continue
        if label not in legs.values:
            legs.unmodelled[0] = True
            continue
        row0, row1 = history.iloc[a], history.iloc[b]
        leg = legs.values[label]
        for key, value in (("t0", row0["t_s"]), ("x0", row0["distance_km"] * 1000.0),
                           ("m0", row0["mass_kg"]), ("h0", row0["altitude_ft"] * FT),
                           ("cas0", row0["cas_kt"] * KT), ("mach0", row0["mach"]),
                           ("h1", row1["altitude_ft"] * FT), ("cas1", row1["cas_kt"] * KT),
                           ("t1", row1["t_s"]), ("gamma0", row0["gamma_deg"] * DEG)):
            leg[key][0] = float(value)
    return legs
