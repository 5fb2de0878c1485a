"""Automatic exposure (the TV camera's auto-iris / light control), closed on the frames the camera saw.

The lamp peak grows as 1/range² (render.py): at 1–2 m with the short lens a fixed exposure saturates the
spot, and the centroid is then refused ("saturated") just when the chase is closing in (seen in Phase 2
runs approaching misaligned). Broadcast cameras of the report's era regulated the video level with an
auto-iris; this controller does the same from the images alone (no truth): after each cycle it looks at
the brightest pixel of the lamp frames and

* halves the exposure when that pixel is at saturation (≥ ``high_dn``),
* raises it toward ``target_dn`` (at most ×2 a cycle) when the brightest pixel is below ``low_dn``,
* keeps it otherwise, within [``min_gain``, 1].

Deterministic (a function of the frames), so runs stay reproducible.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class AutoExposure:
    enabled: bool = True
    gain: float = 1.0
    target_dn: float = 180.0
    low_dn: float = 100.0
    high_dn: float = 250.0
    min_gain: float = 1.0 / 64.0

    def update(self, images: list[np.ndarray]) -> float:
        """Feed a cycle's frames; returns the gain for the next cycle."""
        if not self.enabled or not images:
            return self.gain
        peak = max(float(img.max()) for img in images if img is not None and img.size)
        if peak >= self.high_dn:
            self.gain = max(self.gain / 2.0, self.min_gain)
        elif peak < self.low_dn and self.gain < 1.0:
            self.gain = min(1.0, self.gain * min(2.0, self.target_dn / max(peak, 1.0)))
        return self.gain
