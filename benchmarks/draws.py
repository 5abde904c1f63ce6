"""The climbs the benchmarks fly in batches, drawn over the winglet study's envelope
(260-320 KCAS, FL300-350, M 0.72-0.78, 28-33 t), the same for every script and checkout."""

from __future__ import annotations

import numpy as np
import pandas as pd


def climbs(n: int, seed: int = 1) -> pd.DataFrame:
    """``n`` climb scenarios (``fly_batch`` columns), deterministic from ``seed``."""
    rng = np.random.default_rng(seed)
    return pd.DataFrame({
        "cas2_kt": rng.uniform(260.0, 320.0, n),
        "cruise_alt_ft": rng.uniform(30000.0, 35000.0, n),
        "mach": rng.uniform(0.72, 0.78, n),
        "mass_kg": rng.uniform(28000.0, 33000.0, n),
    })
