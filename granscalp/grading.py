"""Measured grading curves, their modifications, and their place on the paper's map.

A sieve analysis (size against percent passing by mass) is read from CSV, checked row by row, and
interpolated monotonically (PCHIP of percent passing on log size).  In 2D with one grain density, the mass
fraction finer than d is the area fraction finer than d, so a measured curve is sampled by the same
machinery as the paper's beta curve (``psd.sample_diameters``).  Mass below the finest sieve (the pan) is
not simulated: the curve is renormalized over the sieves' range, as every DEM sample scalps its fines.

The laboratory's modifications of a grading (each a parameter of ``sample``, hence sweepable):

* scalping: everything above ``scalp_above`` (and/or below ``scalp_below``) removed, the rest renormalized;
* scalp-and-replace: the oversize mass replaced by the same mass between ``replace_from`` and
  ``scalp_above``, distributed as the curve is in that range;
* parallel scaling: every size divided by ``scale_factor``.

Cuts are sizes of the unscaled (prototype) curve; scaling is applied last.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import sheet
from .psd import BetaCurve, GradingCurve


# ----------------------------------------------------------------- measured curve
class MeasuredCurve(GradingCurve):
    """A sieve curve: sizes (m, increasing) and percent passing (non-decreasing, 100 at the top).

    Parameters
    ----------
    sizes_m
        Sieve sizes (m).
    passing_percent
        Percent passing by mass at each size.
    name
        A label (the file's stem).
    """

    def __init__(self, sizes_m, passing_percent, name: str = "measured"):
        self.sizes = np.asarray(sizes_m, dtype=float)
        self.passing = np.asarray(passing_percent, dtype=float)
        self.name = name
        from scipy import interpolate  # here: scipy.interpolate is a second of every command's start

        self._interp = interpolate.PchipInterpolator(np.log(self.sizes), self.passing / 100.0)

    @property
    def d_min(self) -> float:
        """The finest sieve (m)."""
        return float(self.sizes[0])

    @property
    def d_max(self) -> float:
        """The coarsest sieve, 100 % passing (m)."""
        return float(self.sizes[-1])

    @property
    def fines_fraction(self) -> float:
        """Mass fraction finer than the finest sieve, not simulated."""
        return float(self.passing[0] / 100.0)

    def passing_as_given(self, d) -> np.ndarray:
        """Fraction passing as the analysis gives it (fines included), interpolated."""
        d = np.clip(np.asarray(d, dtype=float), self.d_min, self.d_max)
        return np.clip(self._interp(np.log(d)), 0.0, 1.0)

    def h(self, d) -> np.ndarray:
        """Area fraction finer than d of the simulated grains (renormalized over the sieves' range)."""
        p0 = self.fines_fraction
        return np.clip((self.passing_as_given(d) - p0) / (1.0 - p0), 0.0, 1.0)

    def as_params(self) -> dict:
        """The curve as plain data (what a run's parameters hold)."""
        return {"name": self.name, "size_m": self.sizes.tolist(), "passing_percent": self.passing.tolist()}


def read_curve(path: str | Path, top_size: float | None = None) -> MeasuredCurve:
    """Read and check a sieve sheet (``sheet.read_sheet``: the headers, units and layouts laboratories use, percent
    passing or mass retained with a pan, ``top_size`` (m) beyond the largest sieve); the curve is named after the
    file's stem."""
    sizes, passing = sheet.read_sheet(path, top_size)
    return MeasuredCurve(np.array(sizes), passing, name=Path(path).stem)


def curve_params(path: str | Path, top_size: float | None = None) -> dict:
    """A sieve sheet checked and turned into the plain data a run's ``sample.grading`` holds."""
    return read_curve(path, top_size).as_params()


# ------------------------------------------------------------------ modifications
@dataclass(frozen=True)
class ModifiedCurve(GradingCurve):
    """A grading modified as in the laboratory (see the module's docstring); sizes in m."""

    base: GradingCurve
    scalp_above: float | None = None
    scalp_below: float | None = None
    replace_from: float | None = None
    scale_factor: float = 1.0

    @property
    def name(self) -> str:
        return self.base.name

    @property
    def lo(self) -> float:
        """Smallest kept size of the unscaled curve (m)."""
        return max(self.base.d_min, self.scalp_below or 0.0)

    @property
    def hi(self) -> float:
        """Largest kept size of the unscaled curve (m)."""
        return min(self.base.d_max, self.scalp_above if self.scalp_above is not None else math.inf)

    @property
    def d_min(self) -> float:
        return self.lo / self.scale_factor

    @property
    def d_max(self) -> float:
        return self.hi / self.scale_factor

    def h(self, d) -> np.ndarray:
        u = np.clip(np.asarray(d, dtype=float) * self.scale_factor, self.lo, self.hi)
        lo_h = float(self.base.h(self.lo))
        if self.replace_from is None:
            return np.clip((self.base.h(u) - lo_h) / (float(self.base.h(self.hi)) - lo_h), 0.0, 1.0)
        # Scalp-and-replace: F is the curve above the fines cut; the oversize mass 1 - F(hi) is put into
        # [d_low, hi] in proportion to the curve's own mass there.
        f = (self.base.h(u) - lo_h) / (1.0 - lo_h)
        d_low = max(self.replace_from, self.lo)
        f_low = (float(self.base.h(d_low)) - lo_h) / (1.0 - lo_h)
        f_cut = (float(self.base.h(self.hi)) - lo_h) / (1.0 - lo_h)
        grow = 1.0 + (1.0 - f_cut) / (f_cut - f_low)
        return np.clip(np.where(u <= d_low, f, f_low + (f - f_low) * grow), 0.0, 1.0)

    def problem(self) -> str | None:
        """Why this modification cannot be made of its curve, naming the key; None if it can."""
        base = self.base
        if self.scalp_above is not None and self.scalp_above <= base.d_min:
            return (
                f"sample.scalp_above: expected a size above the curve's smallest ({base.d_min * 1e3:g} mm), "
                f"got {self.scalp_above * 1e3:g} mm"
            )
        if self.scalp_below is not None and self.scalp_below >= self.hi:
            return (
                f"sample.scalp_below: expected a size below the largest kept ({self.hi * 1e3:g} mm), "
                f"got {self.scalp_below * 1e3:g} mm"
            )
        if self.replace_from is not None:
            if self.scalp_above is None:
                return "sample.replace_from: expected sample.scalp_above with it (what is replaced), got null"
            if self.replace_from >= self.hi:
                return (
                    f"sample.replace_from: expected a size below sample.scalp_above ({self.hi * 1e3:g} mm), "
                    f"got {self.replace_from * 1e3:g} mm"
                )
            if float(base.h(self.hi)) - float(base.h(max(self.replace_from, self.lo))) <= 1e-9:
                return (
                    f"sample.replace_from: expected mass between {self.replace_from * 1e3:g} and "
                    f"{self.hi * 1e3:g} mm to scale up, got none"
                )
        return None


def base_curve(sample: dict) -> GradingCurve:
    """The unmodified curve of a run's ``sample`` parameters: the measured one, or the paper's beta curve."""
    grading = sample.get("grading")
    if grading is None:
        return BetaCurve(sample["size_span"], sample["shape_a"], sample["shape_b"], sample["d_max"])
    return MeasuredCurve(grading["size_m"], grading["passing_percent"], grading["name"])


def curve_for(sample: dict) -> GradingCurve:
    """The grading a run samples: its base curve with the run's modifications (the one definition)."""
    base = base_curve(sample)
    cuts = (sample.get("scalp_above"), sample.get("scalp_below"), sample.get("replace_from"))
    scale = float(sample.get("scale_factor") or 1.0)
    if cuts == (None, None, None) and scale == 1.0:
        return base
    return ModifiedCurve(base, *cuts, scale)


#: Solid fraction of a compacted packing (0.83-0.86 measured in the demo): a box's disk count, and the
#: dry run's box width.
COMPACTED_SOLID_FRACTION = 0.84


def box_width(sample: dict, curve: GradingCurve) -> float | None:
    """The box width (m) the sample's count follows from (a device, or a multiple of d_max), or None."""
    if sample.get("device_width") is not None:
        return float(sample["device_width"])
    if sample.get("box_width_in_dmax") is not None:
        return float(sample["box_width_in_dmax"]) * curve.d_max
    return None


def disk_count(sample: dict, curve: GradingCurve | None = None) -> int:
    """Number of disks of a run: from its box (device or width in d_max) at the compacted solid fraction,
    else ``n_particles``, else the count that resolves every class (``min_class_count``)."""
    curve = curve or curve_for(sample)
    width = box_width(sample, curve)
    if width is not None:
        area = COMPACTED_SOLID_FRACTION * width * width * float(sample["aspect_ratio"])
        return max(2, int(round(area / curve.mean_disk_area(sample["n_classes"]))))
    if sample["n_particles"] is not None:
        return int(sample["n_particles"])
    return curve.derived_count(sample["n_classes"], sample["min_class_count"])


def problem(sample: dict, curve: GradingCurve | None = None) -> str | None:
    """Why a run's grading or box cannot be made (one line naming the key), or None."""
    curve = curve or curve_for(sample)
    if isinstance(curve, ModifiedCurve) and (reason := curve.problem()):
        return reason
    width = box_width(sample, curve)
    if width is not None:
        ratio, least = width / curve.d_max, float(sample["min_width_ratio"])
        if ratio < least * (1.0 - 1e-9):  # 0.6 m / 100 mm is 6, not 5.999...
            key = "sample.device_width" if sample.get("device_width") is not None else "sample.box_width_in_dmax"
            return (
                f"{key}: box width / d_max = {width:g} m / {curve.d_max * 1e3:g} mm = {ratio:.3g}, expected at "
                f"least {least:g} (sample.min_width_ratio)"
            )
    return None


# ------------------------------------------------------------------ fit and sizes
def characteristic_sizes(curve: GradingCurve) -> dict:
    """D10, D30, D50, D60 (m), Cu = D60/D10 and Cc = D30^2/(D10 D60), read from the curve as given (by mass).

    A measured curve is read as the standards' semi-log chart reads it (ASTM D6913, ISO 17892-4): percent passing
    linear in log size between sieves (the PCHIP curve that is sampled passes through the same sieve points, and
    differs between them).  A beta curve is read off its own formula.  NaN where the curve starts above the
    percentage (the size is below the finest sieve)."""
    from scipy import optimize

    if isinstance(curve, MeasuredCurve):
        log_d, passing = np.log(curve.sizes), curve.passing / 100.0

        def size(fraction: float) -> float:
            i = int(np.searchsorted(passing, fraction, side="left"))  # the first sieve passing at least it
            if i == 0:
                return float(curve.sizes[0]) if passing[0] == fraction else math.nan
            w = (fraction - passing[i - 1]) / (passing[i] - passing[i - 1])
            return float(np.exp(log_d[i - 1] + w * (log_d[i] - log_d[i - 1])))

    else:
        lo, hi = curve.d_min, curve.d_max

        def size(fraction: float) -> float:
            if float(curve.h(lo)) >= fraction:
                return math.nan
            return float(optimize.brentq(lambda d: float(curve.h(d)) - fraction, lo, hi, xtol=1e-14))

    d10, d30, d50, d60 = size(0.10), size(0.30), size(0.50), size(0.60)
    return {"D10": d10, "D30": d30, "D50": d50, "D60": d60, "Cu": d60 / d10, "Cc": d30 * d30 / (d10 * d60)}


#: The No. 4 sieve (m): a coarse-grained soil more than half of it coarser is a gravel (ASTM D2487).
GRAVEL_SIEVE = 4.75e-3


def grading_words(curve: GradingCurve, sizes: dict | None = None) -> str:
    """The grading in the usual words, with the rule quoted (ASTM D2487, the Unified Soil Classification's
    coarse-grained soils): well graded when Cu >= 4 (gravel) or >= 6 (sand) and 1 <= Cc <= 3, else poorly
    graded; a gravel when less than half passes the 4.75 mm sieve."""
    sizes = sizes or characteristic_sizes(curve)
    cu, cc = sizes["Cu"], sizes["Cc"]
    if not (math.isfinite(cu) and math.isfinite(cc)):
        return "not classified: D10 is below the finest sieve (Cu and Cc need it)"
    passing = getattr(curve, "passing_as_given", curve.h)
    gravel = float(passing(GRAVEL_SIEVE)) < 0.5 if GRAVEL_SIEVE > curve.d_min else True
    kind, least = ("gravel", 4.0) if gravel else ("sand", 6.0)
    well = cu >= least and 1.0 <= cc <= 3.0
    verdict = "well graded" if well else "poorly graded"
    return (
        f"{verdict} {kind}: Cu = {cu:.3g}, Cc = {cc:.3g} (ASTM D2487: a {kind} is well graded when Cu >= {least:g} "
        f"and 1 <= Cc <= 3)"
    )


def fit_beta(curve: GradingCurve, n_points: int = 400) -> dict:
    """The paper's (s, a, b) and d_max fitted to a curve: least squares on the cumulative curve.

    The residual is sampled at ``n_points`` sizes evenly spaced in d over the union of both curves' ranges.
    Returns s, a, b, d_max (m), d_min (m), and the rms and max of the residual (fraction passing).
    """
    from scipy import optimize

    lo, hi = curve.d_min, curve.d_max
    s0 = (hi - lo) / (hi + lo)
    # Start from the curve's own span and top, a = b = 1 (s as its logit, a, b, d_max as logs).
    x0 = [math.log(max(s0, 1e-3) / max(1.0 - s0, 1e-3)), 0.0, 0.0, math.log(hi)]

    def beta(x) -> BetaCurve:
        s = 1.0 / (1.0 + math.exp(-x[0]))  # s in (0, 1)
        return BetaCurve(s, math.exp(x[1]), math.exp(x[2]), math.exp(x[3]))

    def residual(x) -> np.ndarray:
        fit = beta(x)
        d = np.linspace(min(lo, fit.d_min), max(hi, fit.d_max), n_points)
        return fit.h(d) - curve.h(d)

    best = optimize.least_squares(residual, x0, method="lm", xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=20000)
    fit = beta(best.x)
    r = residual(best.x)
    return {
        "s": fit.size_span,
        "a": fit.shape_a,
        "b": fit.shape_b,
        "d_max": fit.d_max,
        "d_min": fit.d_min,
        "residual_rms": float(np.sqrt(np.mean(r * r))),
        "residual_max": float(np.abs(r).max()),
    }


def _mm(size_m: float) -> str:
    return f"{size_m * 1e3:.3g} mm"


def variant_label(sample: dict) -> str:
    """What was done to a run's grading and box, in words (e.g. "scalping at 50 mm, in a 0.6 m device")."""
    parts = []
    if sample.get("replace_from") is not None:
        parts.append(f"scalp-and-replace at {_mm(sample['scalp_above'])} (replaced from {_mm(sample['replace_from'])})")
    elif sample.get("scalp_above") is not None:
        parts.append(f"scalping at {_mm(sample['scalp_above'])}")
    if sample.get("scalp_below") is not None:
        parts.append(f"fines removed below {_mm(sample['scalp_below'])}")
    if float(sample.get("scale_factor") or 1.0) != 1.0:
        parts.append(f"parallel scaling by 1/{sample['scale_factor']:g}")
    if sample.get("device_width") is not None:
        parts.append(f"in a {sample['device_width']:g} m device")
    return ", ".join(parts) or "prototype"


def curve_name(sample: dict) -> str:
    """The name tables and figures give a run's base curve: the sieve CSV's stem, or "beta"."""
    return sample["grading"]["name"] if sample.get("grading") is not None else "beta"


def is_prototype(sample: dict) -> bool:
    """Whether a run simulates its material unmodified and outside any device."""
    return variant_label(sample) == "prototype"
