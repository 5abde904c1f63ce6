"""perfbox: trim-based aero-propulsive aircraft performance."""

from __future__ import annotations

import importlib
from typing import Any

from perfbox.version import __version__

# Public names, imported on first use so that ``import perfbox`` stays light.
_LAZY = {
    "load_aircraft": "perfbox.aircraft",
    "Aircraft": "perfbox.aircraft",
    "trim_climb": "perfbox.trim",
    "trim_accel": "perfbox.trim",
    "trim_level": "perfbox.trim",
    "trim_rating": "perfbox.trim",
    "trim_path": "perfbox.trim",
    "TrimResult": "perfbox.trim",
    "set_kernel": "perfbox.compiled",
    "set_threads": "perfbox.compiled",
    "FlightProfile": "perfbox.flight.profile",
    "Wind": "perfbox.flight.wind",
    "WindTable": "perfbox.flight.wind",
    "WindVector": "perfbox.flight.wind",
    "load_wind": "perfbox.flight.wind",
    "Route": "perfbox.flight.route",
    "builtin_route": "perfbox.flight.route",
    "APDB": "perfbox.apdb",
    "build_apdb": "perfbox.apdb",
    "load_apdb": "perfbox.apdb",
    "FlightResult": "perfbox.flight.profile",
    "fly": "perfbox.flight.profile",
    "fly_batch": "perfbox.flight.profile",
    "run_study": "perfbox.studies",
    "StudyResult": "perfbox.studies",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'perfbox' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted(__all__)
