"""Small synthetic sweep tables for the analysis tests: no model runs, every property by construction."""

import numpy as np
import pandas as pd

from suspopt.core.geometry import STEERING_AXIS_FACTORS
from suspopt.model.performance import PERFORMANCE

CENTRES = {
    "castor_deg": 3.25, "kpi_deg": 13.0, "castor_trail_mm": 16.4, "scrub_radius_mm": -7.7,
    "kingpin_offset_wc_mm": 59.2, "castor_offset_wc_mm": 0.07,
}  # fmt: skip


def synthetic_table(n: int = 60, seed: int = 0) -> pd.DataFrame:
    """A table shaped like a sweep's: config_id, two offsets, six independent random factors, seven
    responses that are distinct linear functions of them plus noise, all converged."""
    rng = np.random.default_rng(seed)
    df = pd.DataFrame({"config_id": np.arange(n)})
    df["h3_dx_mm"] = rng.uniform(-10, 10, n)
    df["h4_dx_mm"] = rng.uniform(-10, 10, n)
    x = rng.normal(size=(n, len(STEERING_AXIS_FACTORS)))
    for j, f in enumerate(STEERING_AXIS_FACTORS):
        df[f] = CENTRES[f] + x[:, j]
    weights = rng.normal(size=(len(STEERING_AXIS_FACTORS), len(PERFORMANCE)))
    y = x @ weights + 0.3 * rng.normal(size=(n, len(PERFORMANCE)))
    for k, r in enumerate(PERFORMANCE):
        df[r] = 1000.0 + 50 * y[:, k]
    df["converged"] = True
    df["error"] = ""
    return df
