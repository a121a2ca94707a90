"""Quadrature encoders as the FPGA's QEP counters see them.

Each motor carries an incremental encoder of CPR lines; x4 decoding gives 4·CPR counts
per motor revolution, i.e. ``counts_per_rad = 4·CPR·gear / 2π`` counts per radian of the
joint.  The counter is zeroed with the arm at the D-H zero (q = 0: the arm is homed), so
the ideal reading of joint j is

    c_j = floor(q_j · counts_per_rad_j)          (an edge is counted once it is passed)

held in a 32-bit two's-complement register that wraps (c mod 2³² mapped to
[−2³¹, 2³¹)), like the hardware counter; a reader unwraps by differencing.

Imperfections for robustness studies (all off by default, seeded, deterministic — a
given seed and input sequence give identical readings on every run and machine since
numpy's PCG64 stream is platform-independent):

* ``noise_counts``: zero-mean Gaussian jitter (σ, counts) on the sampled angle before
  quantisation — models edge jitter / mechanical play, does not accumulate;
* ``miss_prob``: each edge passed during a tick is lost with this probability (a
  binomial draw per joint per tick); a lost edge is lost for good, so the error
  accumulates against the direction of motion, as a real missed count does;
* ``latency_ticks``: the counts reported at tick k are those sampled at tick k − L
  (the reading at reset fills the pipeline).

Limits: the quantiser is exact for |q·counts_per_rad| < 2⁵³ (float64); the wrap is exact
for any integer count.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

INT32_MIN = -(1 << 31)


def wrap_int32(c) -> np.ndarray:
    """Two's-complement 32-bit wrap of integer counts → int32 (c mod 2³² in [−2³¹, 2³¹))."""
    # an int64 → int32 cast keeps the low 32 bits (numpy casts like C on two's-complement
    # machines); the property test checks c ≡ wrap(c) mod 2³² over the int64 range
    return np.asarray(c, dtype=np.int64).astype(np.int32)


@dataclass(frozen=True)
class EncoderConfig:
    noise_counts: float = 0.0
    miss_prob: float = 0.0
    latency_ticks: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.noise_counts) and self.noise_counts >= 0):
            raise ValueError(f"noise_counts must be finite and ≥ 0, got {self.noise_counts!r}")
        if not 0.0 <= self.miss_prob <= 1.0:
            raise ValueError(f"miss_prob must be in [0, 1], got {self.miss_prob!r}")
        if not (isinstance(self.latency_ticks, int) and 0 <= self.latency_ticks <= 10_000):
            raise ValueError(f"latency_ticks must be an int in [0, 10000], got {self.latency_ticks!r}")


class Encoders:
    """The six QEP counters.  ``reset(q)`` then ``sample(q)`` once per tick."""

    def __init__(self, counts_per_rad, config: EncoderConfig | None = None):
        self.counts_per_rad = np.asarray(counts_per_rad, dtype=float)
        if self.counts_per_rad.ndim != 1 or not np.all(self.counts_per_rad > 0):
            raise ValueError("counts_per_rad must be a 1-D array of positive numbers")
        self.config = config or EncoderConfig()
        self.reset(np.zeros_like(self.counts_per_rad))

    def _ideal(self, q: np.ndarray) -> np.ndarray:
        x = np.asarray(q, dtype=float) * self.counts_per_rad
        if self.config.noise_counts > 0:
            x = x + self._rng.normal(0.0, self.config.noise_counts, x.shape)
        return np.floor(x).astype(np.int64)

    def reset(self, q) -> np.ndarray:
        """Restart the counters at joint angles ``q`` (rad); returns the reading."""
        self._rng = np.random.default_rng(self.config.seed)
        self._lost = np.zeros(self.counts_per_rad.shape, dtype=np.int64)
        self._prev = self._ideal(q)
        reading = wrap_int32(self._prev)
        self._pipe = deque([reading] * (self.config.latency_ticks + 1), maxlen=self.config.latency_ticks + 1)
        return reading

    def sample(self, q) -> np.ndarray:
        """Latch the counters for this tick at joint angles ``q`` (rad) → int32 counts."""
        ideal = self._ideal(q)
        if self.config.miss_prob > 0:
            delta = ideal - self._prev
            self._prev = ideal
            missed = self._rng.binomial(np.abs(delta), self.config.miss_prob)
            self._lost -= np.sign(delta) * missed
            ideal = ideal + self._lost
        reading = wrap_int32(ideal)
        if self.config.latency_ticks == 0:
            return reading
        self._pipe.append(reading)
        return self._pipe[0]

    def to_angle(self, counts) -> np.ndarray:
        """Joint angle (rad) of un-wrapped counts (the inverse of the ideal quantiser,
        at the lower edge of the count's cell)."""
        return np.asarray(counts, dtype=float) / self.counts_per_rad
