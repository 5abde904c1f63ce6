"""The winglet's twist actuator: the twist it can follow of a strategy's choice.

A strategy chooses each node's twist on its own (:mod:`perfbox.trim.twist`);
an actuator moves at a limited rate between travel stops. Along a segment's
nodes, in flight order, the twist flown is the commanded one clipped to the
travel stops and to what the rate allows since the previous node::

    ξ_j = clip(ξ*_j, ξ_{j-1} − r |t_j − t_{j-1}|, ξ_{j-1} + r |t_j − t_{j-1}|)

(the actuator follows its command at full rate until it reaches it: the
response of a rate-limited servo to a changing command). The first node of a
segment starts from the twist its previous segment ended with; the first node
of a flight from its own command.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from perfbox.flight.state import Scenarios

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

HELD_TOLERANCE_DEG = 1e-9
"""A node whose twist differs from its command by more than this is held by a limit [deg]."""


def follow(commanded_deg: FloatArray, t_s: FloatArray, last: npt.NDArray[np.intp],
           start_deg: FloatArray, rate_deg_per_s: FloatArray, low_deg: FloatArray,
           high_deg: FloatArray) -> tuple[FloatArray, BoolArray]:
    """The twist an actuator flies along the nodes of a segment, and where a limit holds it.


    Parameters
    ----------
    commanded_deg : ndarray, shape (m, K)
        The strategy's twist at each node [deg], rows in flight order.
    t_s : ndarray, shape (m, K)
        Time at each node [s] (a segment swept backwards in time counts its steps
        by their duration).
    last : ndarray of int, shape (m,)
        Each row's last node; the nodes after it are left as commanded.
    start_deg : ndarray, shape (m,)
        Twist when the segment begins [deg]; NaN: free (the first node as commanded).
    rate_deg_per_s : ndarray, shape (m,)
        Largest twist rate [deg/s] (inf: no limit).
    low_deg, high_deg : ndarray, shape (m,)
        Travel stops [deg] (±inf: none).

    Returns
    -------
    twist_deg : ndarray, shape (m, K)
    held : ndarray of bool, shape (m, K)
        Nodes where the twist is off its command (on a rate or travel limit).
    """
    commanded = np.clip(commanded_deg, low_deg[:, None], high_deg[:, None])
    out = commanded.copy()
    start = np.where(np.isfinite(start_deg), start_deg, commanded[:, 0])
    out[:, 0] = np.clip(start, low_deg, high_deg)
    for j in range(1, out.shape[1]):  # a loop over the nodes, every scenario at once
        reach = rate_deg_per_s * np.abs(t_s[:, j] - t_s[:, j - 1])
        moved = toward(out[:, j - 1], commanded[:, j], reach)
        active = j <= last
        out[active, j] = moved[active]
    held = np.abs(out - commanded_deg) > HELD_TOLERANCE_DEG
    return out, held


def toward(previous_deg: FloatArray, command_deg: FloatArray, reach_deg: FloatArray
           ) -> FloatArray:
    """One step of the actuator: from ``previous_deg`` towards the command, by at most
    ``reach_deg`` (rate × step time) [deg]; a NaN command holds the twist."""
    wanted = np.where(np.isfinite(command_deg), command_deg, previous_deg)
    return previous_deg + np.clip(wanted - previous_deg, -reach_deg, reach_deg)


@dataclass(frozen=True)
class Limits:
    """The twist actuator limits of the rows of a sweep: each row's starting twist [deg]
    (NaN: free), largest rate [deg/s] and travel stops [deg]."""

    start: FloatArray
    rate: FloatArray
    low: FloatArray
    high: FloatArray

    @classmethod
    def of(cls, has_winglet: bool, scenarios: Scenarios, idx: npt.NDArray[np.intp],
           twist0: FloatArray | None) -> Limits | None:
        """The limits of the scenarios ``idx`` (``twist0``: their starting twist); None when
        none applies (no winglet, or no scenario of the batch has a limit)."""
        if not (has_winglet and scenarios.twist_limited):
            return None
        m = idx.size
        rate = (np.full(m, np.inf) if scenarios.twist_rate_deg_per_s is None
                else scenarios.twist_rate_deg_per_s[idx])
        travel = scenarios.twist_travel_deg
        low, high = ((np.full(m, -np.inf), np.full(m, np.inf)) if travel is None
                     else (travel[0][idx], travel[1][idx]))
        start = np.full(m, np.nan) if twist0 is None else np.asarray(twist0, dtype=float)
        return cls(start=start, rate=rate, low=low, high=high)

    def step(self, previous_deg: FloatArray, command_deg: FloatArray, dt_s: FloatArray
             ) -> FloatArray:
        """The twist one step of ``dt_s`` [s] from ``previous_deg`` towards the command
        (clipped to the travel stops) [deg]."""
        return toward(previous_deg, np.clip(command_deg, self.low, self.high),
                      self.rate * np.abs(dt_s))

    def follow(self, commanded: FloatArray, t: FloatArray, rows: npt.NDArray[np.intp],
               cols: npt.NDArray[np.intp], last: npt.NDArray[np.intp],
               shape: tuple[int, int]) -> FloatArray:
        """The flat twist the actuator flies from the flat command, at the node times
        ``t`` (m, K)."""
        grid = np.full(shape, np.nan)
        grid[rows, cols] = commanded
        twist, _ = follow(grid, t, last, self.start, self.rate, self.low, self.high)
        return twist[rows, cols]
