"""Statistics of the transition criterion (paper Section III), in numpy/scipy only.

Nothing here imports Drake, so the same code evaluates a live ``LeafSystem`` tick and a recorded
data set offline.

Notation (paper eqs. 3-9): x_k are the robot's grasp points, x^e_k the object's, stacked to
dimension d; r_k = ||x_k - x^e_k|| is the measured distance and D the true one.  The per-axis
noise of the difference is sigma~ (``noise_std``; with noise on both sides
sigma~^2 = sigma^2 + sigma_e^2).  A window holds the last T_k measured distances.

The contact probability P(D <= delta) has three interchangeable modes:

``normal`` (paper, d*T_k >= 50)
    P = Phi((delta - mu)/s).  mu is the window mean of r.  Under the paper's upper-bound model
    (eq. 4, r = D + ||eps~||) mu = D + sigma~*m_d >= D (eq. 6a, with the printed slip
    Sigma~^-2 read as sigma~), so using mu itself as the location over-states the distance and
    the test errs towards "not yet in contact".  The spread ``s`` is

    - ``spread="standard_error"`` (default): s = sqrt(Sigma~ / n), the standard error of the
      window mean.  This is the paper's own central-limit argument ("the mean of the distance
      converges to the true expected value") and the only reading under which P can approach 1
      while the hold distance sits within a couple of sigma~ of delta.
    - ``spread="per_sample"``: s = sqrt(Sigma~), the spread of a single sample (eq. 6b).  With it
      P saturates below 1 near the boundary (1-D example in contact: P ~ 0.96-0.98), so a
      confidence of 0.99 is never reached there.

    Sigma~ is the window's sample variance of r (eq. 6b: it contains Var(D) over the window and
    the noise variance), floored at the model noise variance sigma~^2 (d - m_d^2) (the printed
    Sigma~^-4 slip read as sigma~^2) so a window of repeated samples cannot claim certainty.

``chi`` (paper, small d*T_k)
    The same location and spread, with a chi law of d degrees of freedom, shifted and scaled
    to zero mean and standard deviation s, in place of the normal law:
    P = P(chi_d >= m_d + sqrt(d - m_d^2) * (mu - delta)/s).  For large d it tends to ``normal``.
    Its left tail is short (chi_d >= 0), so it reaches 1 exactly once mu < delta - s*m_d/s_d:
    it is less conservative than ``normal`` at the same confidence.

``exact`` (beyond the paper)
    If D is constant over the window, S = sum r_i^2 / sigma~^2 follows a noncentral chi-square
    law with n*d degrees of freedom and noncentrality n*D^2/sigma~^2.  S grows with D, so
    P = 1 - F(S; n*d, n*delta^2/sigma~^2) is one minus the p-value of the test of
    "D >= delta": a frequentist confidence, not a posterior (a posterior would need a prior on
    D).  It needs ``noise_std > 0``.

Breaking contact (paper footnote 1) uses the lower-bound model D = r - ||eps~||: the
*separation* probability P(D > delta) is computed with the location mu - sigma~*m_d, so a
selector leaves contact only when it is confident the object has gone.  In ``exact`` mode the
separation probability is F(S; ...) itself.

Signed distances (``noise_model="signed"``, beyond the paper)
    The readings above are for a *norm*, r = ||x - x^e + eps~||, whose noise biases r upwards
    by sigma~*m_d.  A signed distance from a point to a surface (a plane, a convex shape: the
    measurements of :mod:`handover_drake.criterion.point_to_geometry_distance`) is not a norm:
    near the surface it is the projection of the point's offset on the surface normal, so a
    Gaussian noise of per-axis sigma~ on the point gives r = D + n, n ~ N(0, sigma~^2), with no
    bias (to first order in sigma~ over the surface's radius of curvature; exactly for a plane).
    Two readings fit it:

    - ``normal``: P = Phi((delta - mu)/s) with s as above but Sigma~ floored at sigma~^2 (the
      variance of one sample, not sigma~^2 (d - m_d^2)); the separation probability uses the
      same location (no bias to remove): P(D > delta) = 1 - P(D <= delta).
    - ``exact``: the one-sided z-test of "D >= delta" with known sigma~: if D is constant over
      the window, mu ~ N(D, sigma~^2/n) exactly, so P = Phi((delta - mu) sqrt(n)/sigma~) is one
      minus the test's p-value (a confidence, as the norm's ``exact``), and the separation
      probability is that p-value.
    - ``chi`` does not apply (no chi law behind a signed distance) and is refused.

Missing samples: a NaN distance (marker lost, invalid flag) *skips* that tick: it occupies its
slot of the window, which therefore always spans the last T_k ticks in time, but it does not
enter the statistics; n counts the valid samples.  While n < ``min_valid`` there is no evidence
either way and both probabilities are 0, so a selector holds its mode.  A probability is never
NaN.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import special

MODES = ("normal", "chi", "exact")
SPREADS = ("standard_error", "per_sample")
NOISE_MODELS = ("norm", "signed")
"""How the measurement noise enters the distance (module docstring): a norm of a noisy
difference (the paper's r = ||x - x^e||) or a signed distance with additive normal noise."""


def chi_moments(d: int) -> tuple[float, float]:
    """Mean m_d and variance d - m_d^2 of the chi distribution with ``d`` degrees of freedom.

    m_d = sqrt(2) Gamma((d+1)/2) / Gamma(d/2); for d = 3: (1.595769, 0.453521).
    """
    if d < 1 or int(d) != d:
        raise ValueError(f"dimension d must be a positive integer, got {d!r}")
    mean = math.sqrt(2.0) * math.exp(math.lgamma((d + 1) / 2.0) - math.lgamma(d / 2.0))
    return mean, d - mean * mean


@dataclass(frozen=True)
class CriterionParameters:
    """Parameters of the windowed contact criterion (checked on construction).

    Attributes:
        dimension: d, the length of the stacked position vectors (two 3-D grasp points: 6).
        window_size: T_k, the number of ticks in the window (>= 2).
        contact_distance: delta [m], the true distance at or below which the robot is in
            contact (> 0).  With markers inside the object it is "offset + tolerance".
        noise_std: sigma~ [m], per-axis standard deviation of the difference noise
            (sqrt(sigma^2 + sigma_e^2)); >= 0, and > 0 for ``mode="exact"``.
        mode: "normal", "chi" or "exact" (see the module docstring).
        spread: "standard_error" (default) or "per_sample"; used by "normal" and "chi".
        min_valid: fewest valid samples in the window for any evidence (2 <= min_valid <= T_k).
        noise_model: "norm" (default: r = ||x - x^e||, the paper's) or "signed" (a signed
            distance to a surface, r = D + N(0, sigma~^2)); "signed" admits the "normal" and
            "exact" modes only.
    """

    dimension: int
    window_size: int
    contact_distance: float
    noise_std: float
    mode: str = "normal"
    spread: str = "standard_error"
    min_valid: int = 2
    noise_model: str = "norm"

    def __post_init__(self):
        if not isinstance(self.dimension, (int, np.integer)) or self.dimension < 1:
            raise ValueError(f"dimension must be a positive integer, got {self.dimension!r}")
        if not isinstance(self.window_size, (int, np.integer)) or self.window_size < 2:
            raise ValueError(f"window_size (T_k) must be an integer >= 2, got {self.window_size!r}")
        if not (self.contact_distance > 0 and math.isfinite(self.contact_distance)):
            raise ValueError(
                f"contact_distance (delta) must be a positive finite number, got {self.contact_distance!r}"
            )
        if not (self.noise_std >= 0 and math.isfinite(self.noise_std)):
            raise ValueError(f"noise_std (sigma) must be finite and >= 0, got {self.noise_std!r}")
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        if self.spread not in SPREADS:
            raise ValueError(f"spread must be one of {SPREADS}, got {self.spread!r}")
        if self.mode == "exact" and self.noise_std == 0:
            raise ValueError("mode 'exact' needs noise_std > 0 (the test is scaled by sigma)")
        if self.noise_model not in NOISE_MODELS:
            raise ValueError(f"noise_model must be one of {NOISE_MODELS}, got {self.noise_model!r}")
        if self.noise_model == "signed" and self.mode == "chi":
            raise ValueError("mode 'chi' does not apply to a signed distance (its noise is normal, not a norm's): "
                             "use 'normal' or 'exact'")
        if not (2 <= self.min_valid <= self.window_size):
            raise ValueError(
                f"min_valid must be in [2, window_size={self.window_size}], got {self.min_valid!r}"
            )
        # Derived constants of the per-tick path (the dataclass is frozen, hence object.__setattr__).
        m_d, v_d = chi_moments(int(self.dimension))
        signed = self.noise_model == "signed"
        derived = dict(
            _chi_mean=m_d,
            _chi_std=math.sqrt(v_d),
            # The bias of r per sigma~ (the separation location's shift) and the variance floor
            # of one sample: m_d and sigma~^2 (d - m_d^2) for a norm, 0 and sigma~^2 signed.
            _bias=0.0 if signed else m_d,
            _noise_var=self.noise_std**2 * (1.0 if signed else v_d),
            _sigma2=self.noise_std**2,
            _delta2_over_sigma2=(self.contact_distance / self.noise_std) ** 2 if self.noise_std > 0 else math.inf,
        )
        for key, value in derived.items():
            object.__setattr__(self, key, value)


def check_confidence(confidence: float, name: str = "confidence") -> float:
    """Return ``confidence`` (delta_p) if it lies in the open interval (0, 1), else raise."""
    if not (0.0 < confidence < 1.0):
        raise ValueError(f"{name} (delta_p) must lie in (0, 1), got {confidence!r}")
    return float(confidence)


def probabilities(n: float, mean: float, var: float, sum_sq: float, p: CriterionParameters):
    """Contact P(D <= delta) and separation P(D > delta) of one window: the per-tick path.

    ``n`` is the number of valid samples, ``mean`` and ``var`` their mean and sample variance
    (ddof 1), ``sum_sq`` the sum of their squares (as :meth:`RunningWindow.stats` returns them).
    Scalar ``math`` code, because numpy's per-call overhead on scalars would cost several times
    a whole Drake tick; :func:`probabilities_batch` is the same formula over arrays, and the
    tests hold both against scipy.stats.  Returns (contact, separation), both 0 when
    n < p.min_valid.
    """
    if n < p.min_valid:
        return 0.0, 0.0
    sigma = p.noise_std
    if p.mode == "exact":
        if p.noise_model == "signed":  # the z-test: mean ~ N(D, sigma^2 / n)
            z = (mean - p.contact_distance) * math.sqrt(n) / sigma
            return 0.5 * math.erfc(z * _SQRT1_2), 0.5 * math.erfc(-z * _SQRT1_2)
        cdf = float(special.chndtr(sum_sq / p._sigma2, n * p.dimension, n * p._delta2_over_sigma2))
        return 1.0 - cdf, cdf
    s2 = var if var > p._noise_var else p._noise_var  # also replaces a NaN variance
    if p.spread == "standard_error":
        s2 /= n
    s = math.sqrt(s2) if s2 > 0.0 else 1e-300
    z_contact = (mean - p.contact_distance) / s
    z_separation = z_contact - sigma * p._bias / s
    if p.mode == "normal":
        return 0.5 * math.erfc(z_contact * _SQRT1_2), 0.5 * math.erfc(-z_separation * _SQRT1_2)
    d, m_d, s_d = p.dimension, p._chi_mean, p._chi_std
    return _chi_sf(m_d + s_d * z_contact, d, math), 1.0 - _chi_sf(m_d + s_d * z_separation, d, math)


def probabilities_batch(n, mean, var, sum_sq, p: CriterionParameters):
    """:func:`probabilities` elementwise over arrays (the batch path)."""
    n = np.asarray(n, dtype=float)
    enough = n >= p.min_valid
    n_safe = np.where(enough, n, p.min_valid)
    if p.mode == "exact" and p.noise_model == "signed":
        z = (np.asarray(mean, dtype=float) - p.contact_distance) * np.sqrt(n_safe) / p.noise_std
        contact, separation = special.ndtr(-z), special.ndtr(z)
    elif p.mode == "exact":
        cdf = special.chndtr(np.asarray(sum_sq) / p._sigma2, n_safe * p.dimension, n_safe * p._delta2_over_sigma2)
        contact, separation = 1.0 - cdf, cdf
    else:
        s2 = np.fmax(np.asarray(var, dtype=float), p._noise_var)  # fmax skips a NaN variance
        if p.spread == "standard_error":
            s2 = s2 / n_safe
        s = np.where(s2 > 0.0, np.sqrt(s2), 1e-300)
        z_contact = (np.asarray(mean, dtype=float) - p.contact_distance) / s
        z_separation = z_contact - p.noise_std * p._bias / s
        if p.mode == "normal":
            contact, separation = special.ndtr(-z_contact), special.ndtr(z_separation)
        else:
            d, m_d, s_d = p.dimension, p._chi_mean, p._chi_std
            contact = _chi_sf(m_d + s_d * z_contact, d, np)
            separation = 1.0 - _chi_sf(m_d + s_d * z_separation, d, np)
    return np.where(enough, contact, 0.0), np.where(enough, separation, 0.0)


_SQRT1_2 = math.sqrt(0.5)


def _chi_sf(x, d: int, xp):
    """Survival function of the chi law with d degrees of freedom (1 for x <= 0).

    Closed forms of the regularised upper incomplete gamma Q(d/2, x^2/2) for integer d
    (tens of times faster than scipy's general routine); ``xp`` is ``math`` or ``numpy``.
      even d = 2k:   Q = exp(-y) sum_{j<k} y^j / j!
      odd d = 2k+1:  Q = erfc(sqrt y) + exp(-y) sum_{j<k} y^(j+1/2) / Gamma(j + 3/2)
    """
    if xp is math:
        x = min(x if x > 0.0 else 0.0, CHI_X_CAP)
        erfc = math.erfc
        y = min(0.5 * x * x, CHI_Y_CAP)
    else:
        x = np.minimum(np.maximum(x, 0.0), CHI_X_CAP)
        erfc = special.erfc
        y = np.minimum(0.5 * x * x, CHI_Y_CAP)
    k, odd = divmod(d, 2)
    if odd:
        term = xp.sqrt(y) / _HALF_GAMMA  # y^(1/2) / Gamma(3/2)
        total = erfc(xp.sqrt(y))
        series = 0.0
        for j in range(k):
            series = series + term
            term = term * y / (j + 1.5)
    else:
        term = 1.0 + 0.0 * y
        total = 0.0
        series = 0.0
        for j in range(k):
            series = series + term
            term = term * y / (j + 1.0)
    return total + xp.exp(-y) * series


_HALF_GAMMA = math.gamma(1.5)
CHI_Y_CAP = 746.0
"""Where y = x^2 / 2 is capped: exp(-746) is 0.0 in double precision, and so is erfc(sqrt 746),
so the closed form is 0 from there on, and capping keeps its series finite (an infinite x, as
a zero noise makes of a mean beyond delta, gave 0 * inf = NaN)."""
CHI_X_CAP = 1e150
"""x is capped first so that x^2 cannot overflow (any x above sqrt(2 * 746) gives y = the cap)."""


class RunningWindow:
    """Statistics of the last ``size`` samples with an O(1) update per sample.

    The whole state is one flat float array (``self.state``: a header, then the ring buffer;
    entries past ``HEADER + size`` are the owner's and left alone), so a Drake system can keep
    it in its discrete state and two Contexts never share a window.  NaN samples occupy a slot but are
    skipped by the statistics (see the module docstring).

    Sums are kept relative to a shift (the first valid value, then the mean at each refresh) to
    avoid cancellation in the variance, and are recomputed exactly from the buffer every
    ``refresh_every`` pushes so rounding cannot accumulate (amortised O(T_k / refresh_every)),
    and at once when an outlier leaves the window.
    """

    # Layout of the state array: a header, then the ring buffer.
    HEAD, COUNT, SUM, SUM_SQ, SHIFT, SINCE_REFRESH = range(6)
    HEADER = 6

    def __init__(self, size: int, state: np.ndarray | None = None, refresh_every: int = 1024):
        if size < 1:
            raise ValueError(f"window size must be >= 1, got {size!r}")
        self.size = int(size)
        self.refresh_every = int(refresh_every)
        self.state = self.initial_state(size) if state is None else state
        if self.state.ndim != 1 or self.state.size < self.HEADER + self.size:
            raise ValueError(f"state must be a vector of at least {self.HEADER + self.size} values, got {self.state.shape}")

    @classmethod
    def initial_state(cls, size: int) -> np.ndarray:
        """State of an empty window: every slot missing."""
        state = np.zeros(cls.HEADER + size)
        state[cls.HEADER:] = np.nan
        return state

    def push(self, value: float):
        """Add one sample (NaN for a missing one), dropping the oldest; return :meth:`stats`.

        The header is read into Python floats once and written back once: this runs every
        tick of a Drake system, where each numpy element access costs as much as the arithmetic.
        """
        s = self.state
        head, count, s1, s2, shift, since = s[:6].tolist()
        slot = self.HEADER + int(head)
        old = s.item(slot)
        cancelled = False
        if old == old:  # not NaN
            dev = old - shift
            count -= 1.0
            s1 -= dev
            s2 -= dev * dev
            # Removing a far-off sample (an outlier) leaves the sums as small differences of
            # large numbers: recompute them exactly rather than carry the rounding.
            cancelled = dev * dev > 1e6 * abs(s2)
        if value == value:
            if count == 0.0:
                # Empty window: restart the sums exactly around the new sample.
                shift, s1, s2 = value, 0.0, 0.0
            else:
                dev = value - shift
                s1 += dev
                s2 += dev * dev
            count += 1.0
        s[slot] = value
        head = head + 1.0 if head + 1.0 < self.size else 0.0
        s[:6] = (head, count, s1, s2, shift, since + 1.0)
        if cancelled or since + 1.0 >= self.refresh_every:
            self.refresh()
            return self.stats()
        return self._stats(count, s1, s2, shift)

    def refresh(self) -> None:
        """Recompute the sums exactly from the buffer, shifted by the current mean."""
        s = self.state
        values = s[self.HEADER : self.HEADER + self.size]
        valid = values[~np.isnan(values)]
        s[1] = valid.size
        s[5] = 0.0
        if valid.size:
            shift = float(valid.mean())
            dev = valid - shift
            s[4] = shift
            s[2] = float(dev.sum())
            s[3] = float(dev @ dev)
        else:
            s[2:5] = 0.0

    @property
    def count(self) -> int:
        """Number of valid samples in the window."""
        return int(self.state[1])

    def stats(self) -> tuple[float, float, float, float]:
        """(n, mean, sample variance (ddof 1), sum of squares) of the valid samples.

        Mean is NaN for an empty window and the variance is NaN for fewer than two samples.
        """
        _, count, s1, s2, shift, _ = self.state[:6].tolist()
        return self._stats(count, s1, s2, shift)

    @staticmethod
    def _stats(n, s1, s2, shift):
        if n == 0.0:
            return 0.0, math.nan, math.nan, 0.0
        dev_mean = s1 / n
        var = max((s2 - s1 * dev_mean) / (n - 1.0), 0.0) if n > 1.0 else math.nan
        return n, shift + dev_mean, var, s2 + 2.0 * shift * s1 + n * shift * shift


def window_stats(distances, window_size: int):
    """Batch path: window statistics of whole recorded series at once.

    ``distances`` has shape (..., steps) (e.g. trials x steps) with NaN for missing samples.
    The window at step k covers steps k-T_k+1 .. k, with missing slots before the first sample,
    exactly as :class:`RunningWindow` sees the same series.  Returns (n, mean, var, sum_sq), each
    of the input's shape.
    """
    r = np.asarray(distances, dtype=float)
    if window_size < 1:
        raise ValueError(f"window_size must be >= 1, got {window_size!r}")
    valid = ~np.isnan(r)
    # Centre each series so the variance does not suffer from cancellation.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN series: centre 0 below
        centre = np.nanmean(r, axis=-1, keepdims=True)
    centre = np.where(np.isnan(centre), 0.0, centre)
    dev = np.where(valid, r - centre, 0.0)
    n = _window_sum(valid.astype(float), window_size)
    s1 = _window_sum(dev, window_size)
    s2 = _window_sum(dev * dev, window_size)
    with np.errstate(invalid="ignore", divide="ignore"):
        dev_mean = s1 / n
        mean = centre + dev_mean
        var = np.where(n > 1, np.maximum(s2 - s1 * dev_mean, 0.0) / (n - 1), np.nan)
    sum_sq = s2 + 2.0 * centre * s1 + n * centre * centre
    return n, mean, var, sum_sq


def _window_sum(values, window_size):
    """Sum of each value and the window_size - 1 before it along the last axis.

    A difference of cumulative sums: O(1) per sample.  The inputs are centred per series, so the
    rounding of the running sum stays near eps * steps * spread, far below the statistics.
    """
    c = np.cumsum(values, axis=-1)
    out = c.copy()
    out[..., window_size:] -= c[..., :-window_size]
    return out


def contact_probability_batch(distances, p: CriterionParameters):
    """Batch path: (contact, separation) probabilities for every step of recorded series.

    ``distances`` has shape (..., steps), NaN for missing samples; see :func:`window_stats`.
    """
    n, mean, var, sum_sq = window_stats(distances, p.window_size)
    return probabilities_batch(n, mean, var, sum_sq, p)


def distances(system_positions, agent_positions):
    """Measured distance r_k = ||x_k - x^e_k|| over the last axis (NaN where either is NaN)."""
    a = np.asarray(system_positions, dtype=float)
    b = np.asarray(agent_positions, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"system and agent positions differ in shape: {a.shape} vs {b.shape}")
    return np.linalg.norm(a - b, axis=-1)
