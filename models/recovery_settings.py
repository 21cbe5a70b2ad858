"""Settings of the hole-axis recovery methods: navigation's thresholds and switches, one frozen
dataclass per method, configured from a scenario's ``[recovery.<method>]`` tables.

They live in ``models`` (not in ``navigation/recovery``) because a scenario configures them and
``models`` is the layer every other imports; nothing here is a property of the twin.  Each field
says its unit and why it has its default.  No field may hold a number that only the twin knows
(the detector's blur comes from calibration, ``ImagingSetup.blur_sigma_px``).
"""

from __future__ import annotations

from dataclasses import dataclass

from models.config import param


@dataclass(frozen=True, kw_only=True)
class ShotChecks:
    """The checks every shot passes before any method sees it."""

    blank_contrast: float = param(
        0.05, lo=0.0, hi=1.0, doc="(max - min) / max below this: a blank shot, nothing in it"
    )
    saturated_fraction: float = param(
        0.5, lo=0.0, hi=1.0, doc="more of the pixels than this at 0 or 65535: black or saturated"
    )


@dataclass(frozen=True, kw_only=True)
class SpotSearch:
    """The holes sought as the band's bright spots (``navigation.recovery.hole_spots``), where
    the edge windows hold noise (a nearly black nail).  Design choices, none fitted to a shot."""

    min_contrast: float = param(
        10.0,
        lo=0.0,
        hi=1e6,
        doc="a hole's bright spot over the metal around it, in units of the shot's median "
        "gradient (ten times the noise's own gradient)",
    )
    metal_percentile: float = param(
        20.0,
        unit="%",
        lo=0.0,
        hi=100.0,
        doc="this percentile of a spot's square, or of the band's profile, is the metal's level "
        "(a hole fills about a sixth of its square; the profile is mostly metal)",
    )
    central_fraction: float = param(
        0.5,
        lo=0.05,
        hi=1.0,
        doc="the band's central share averaged across for its profile (clear of its contours)",
    )
    side_tolerance: float = param(
        0.3,
        lo=0.0,
        hi=1.0,
        doc="a spot's sides, a hole's diameter before and after it, may rise this share of its "
        "own rise over the metal (more: no metal on both sides, e.g. past the tip)",
    )
    picks_per_hole: int = param(
        3, lo=1, hi=20, doc="profile peaks tried per hole before the search gives up"
    )


@dataclass(frozen=True, kw_only=True)
class HoleDetection:
    """Seed 001's nail band and hole detectors (the ``frontoparallel`` method, and the ``model``
    method's starting poses)."""

    edge_sigma_px: float = param(
        1.5, unit="px", lo=0.3, hi=10.0, doc="Gaussian smoothing of sqrt(counts) before Canny"
    )
    canny_low: float = param(
        2.1, lo=0.0, hi=1000.0, doc="Canny's low threshold, in median gradients of the shot"
    )
    canny_high: float = param(
        5.6, lo=0.0, hi=1000.0, doc="Canny's high threshold, in median gradients of the shot"
    )
    theta_step_deg: float = param(
        1.0, unit="deg", lo=0.1, hi=10.0, doc="the band Hough's angular bin"
    )
    gradient_tolerance_deg: float = param(
        6.0, unit="deg", lo=0.5, hi=45.0, doc="an edge votes for lines within this of its normal"
    )
    depth_range_mm: tuple[float, float] = param(
        (300.0, 1000.0), unit="mm", lo=50.0, hi=2000.0, doc="source-to-nail depths searched"
    )
    min_band_votes: int = param(
        60, lo=1, hi=100000, doc="edge votes a nail contour line needs (both lines of the band)"
    )
    darkness_ratio: float = param(
        0.95,
        lo=0.0,
        hi=1.0,
        doc="a nail band's inside median (sqrt grey) under this fraction of its outside: scatter "
        "and glare lift a real nail's inside to 0.6-0.9",
    )
    min_hole_edges: int = param(20, lo=3, hi=10000, doc="edge pixels a hole's outline needs")
    spots: SpotSearch = param(
        SpotSearch(), doc="the bright-spot search, where noise edges fill a nearly black nail"
    )
    hull_tolerance_px: float = param(
        1.5, unit="px", lo=0.0, hi=20.0, doc="edges this close to the convex hull are the outline"
    )
    diameter_tolerance: float = param(
        0.35, lo=0.0, hi=1.0, doc="a hole's fitted diameter off the expected by more: not a hole"
    )
    outline_tilt_factor: float = param(
        0.5,
        lo=0.0,
        hi=2.0,
        doc="effective hole length over the nail's diameter in the outline's tilt law "
        "(measured on rendered shots: minor/major = cos a - k sin a, k = 0.7-1.4)",
    )
    tip_clear_mm: tuple[float, float] = param(
        (5.0, 20.0),
        unit="mm",
        lo=0.0,
        hi=200.0,
        doc="past the most distal hole, beyond its distance from the tip, the band is sampled "
        "over this range to tell the tip's side (no metal there; metal past the proximal hole)",
    )

    def __post_init__(self) -> None:
        for name in ("depth_range_mm", "tip_clear_mm"):
            near, far = getattr(self, name)
            if not near < far:
                raise ValueError(f"{name} {(near, far)}: the near end must be first")


@dataclass(frozen=True, kw_only=True)
class FrontoparallelSettings:
    """Yaniv & Joskowicz's fronto-parallel method (seed 001) and its positioning aid."""

    detection: HoleDetection = param(HoleDetection(), doc="the band and hole detectors")
    max_residual_px: float = param(
        1.0, unit="px", lo=0.0, hi=20.0, doc="a hole ellipse's RMS residual above this: refused"
    )
    min_axis_ratio: float = param(
        0.9, lo=0.0, hi=1.0, doc="holes more elliptic than this are not fronto-parallel: refused"
    )
    max_tilt_deg: float = param(
        0.5,
        unit="deg",
        lo=0.0,
        hi=90.0,
        doc="a hole whose outline says it is tilted more from its ray: refused (the method takes "
        "each axis on its ray, so its error is the tilt: half of guidance's 1 deg, the rest for "
        "the outline law's spread and the ratio's noise)",
    )
    angular_sign: float = param(
        1.0,
        lo=-1.0,
        hi=1.0,
        doc="sign of the C-arm's angular rotation about image x (the C-arm design's convention)",
    )
    orbital_sign: float = param(
        1.0,
        lo=-1.0,
        hi=1.0,
        doc="sign of the C-arm's orbital rotation about image y (the C-arm design's convention)",
    )


@dataclass(frozen=True, kw_only=True)
class PieceFitSettings:
    """The Levenberg-Marquardt intensity fit of one nail piece (``model`` method)."""

    roi_pad_px: int = param(
        4, unit="px", lo=0, hi=50, doc="box beyond the region of interest: the blur's reach"
    )
    max_iterations: int = param(40, lo=1, hi=10000, doc="cost evaluations of one fit at most")
    stop_decrease_noise_var: float = param(
        0.1,
        lo=0.0,
        hi=100.0,
        doc="stop when a step gains less (noise variances): a small fraction of the pose's sd",
    )
    lambda_min: float = param(
        1e-4, lo=0.0, hi=1.0, doc="damping floor: a rejected step costs one evaluation to climb"
    )
    background_knots: int = param(
        6, lo=1, hi=50, doc="cubic B-spline intervals of the log-background along the nail"
    )
    background_degree: int = param(
        2, lo=0, hi=6, doc="polynomial degree of the log-background across the nail"
    )


@dataclass(frozen=True, kw_only=True)
class ModelSettings:
    """The model-based method: 2D/3D intensity registration of the nail design."""

    detection: HoleDetection = param(HoleDetection(), doc="the detectors giving the starts")
    fit: PieceFitSettings = param(PieceFitSettings(), doc="the piece fit")
    roi_along_mm: float = param(
        9.0, unit="mm", lo=1.0, hi=50.0, doc="ROI half-length along the nail (tip 15 mm away)"
    )
    roi_margin_mm: float = param(
        2.0, unit="mm", lo=0.0, hi=20.0, doc="ROI beyond the nail's contour, each side"
    )
    segment_half_mm: float = param(
        20.0, unit="mm", lo=5.0, hi=100.0, doc="the straight nail piece modelled around a hole"
    )
    max_chi: float = param(
        1.6, lo=1.0, hi=100.0, doc="Pearson residual RMS above this: the model does not fit"
    )
    coarse_bin: int = param(
        2, lo=1, hi=8, doc="the starts are first fitted on the shot binned this many px square"
    )
    coarse_stop_decrease: float = param(
        1.0, lo=0.0, hi=100.0, doc="the coarse fits stop earlier: they need only reach the basin"
    )
    fit_threads: int = param(2, lo=1, hi=64, doc="threads the fits of one pass run on")
    depth_scan: tuple[float, float, int] = param(
        (0.95, 1.01, 7),
        doc="fractions of the band-width depth tried before fitting (lo, hi, count): the "
        "apparent width puts a start a few per cent deep",
    )
    min_sign_margin: float = param(
        25.0, lo=0.0, hi=1e6, doc="cost difference (noise variances) that picks one of 2 mirrors"
    )
    same_axis_deg: float = param(
        0.3, unit="deg", lo=0.0, hi=10.0, doc="mirror candidates closer than this are one answer"
    )
    max_nail_axis_spread_deg: float = param(
        3.0, unit="deg", lo=0.0, hi=90.0, doc="the holes' fitted nail axes may differ this much"
    )
    max_move_mm: float = param(
        3.0, unit="mm", lo=0.0, hi=50.0, doc="fitted centre from the detected one, across the ray"
    )
    max_blur_excess_px: float = param(
        1.5,
        unit="px",
        lo=0.0,
        hi=20.0,
        doc="a hole's fitted blur past the calibrated one by more: motion or defocus, refused "
        "(a real chain's spread, 0.5-2 px, stays within it; a 3 px motion blur does not)",
    )
    max_spacing_error_mm: float = param(
        1.5,
        unit="mm",
        lo=0.0,
        hi=50.0,
        doc="fitted hole spacing off the design's: a nail of another size at another depth",
    )
    max_hole_axis_spread_deg: float = param(
        1.1,
        unit="deg",
        lo=0.0,
        hi=90.0,
        doc="the holes' own axes may differ this much (the nail's bend between them; about 1 "
        "% of Krettek's nails refused for their bend alone)",
    )
    two_shot_max_hole_axis_spread_deg: float = param(
        1.1,
        unit="deg",
        lo=0.0,
        hi=90.0,
        doc="the same when two views are fitted together (each hole's axis is better known)",
    )

    def __post_init__(self) -> None:
        lo, hi, count = self.depth_scan
        if not 0.0 < lo <= hi or count < 1:
            raise ValueError(f"depth_scan {self.depth_scan}: needs 0 < lo <= hi and count >= 1")


@dataclass(frozen=True, kw_only=True)
class ToolcurveSettings:
    """Seed 000's tool-curve method (its database is state, built pre-operatively)."""

    smooth_sigma_px: float = param(
        1.5, unit="px", lo=0.0, hi=10.0, doc="Gaussian smoothing before segmentation"
    )
    hole_level: float = param(
        0.5, lo=0.0, hi=1.0, doc="a hole pixel is brighter than this fraction of the surroundings"
    )
    min_fill: float = param(
        0.8, lo=0.0, hi=1.0, doc="blob area over its ellipse's below this: not elliptic"
    )
    min_hole_area_px: float = param(20.0, unit="px^2", lo=0.0, hi=1e6, doc="smaller: not a hole")
    min_nail_aspect: float = param(
        3.0, lo=1.0, hi=100.0, doc="the nail band's length over its width at least"
    )
    dark_fraction: float = param(
        0.1,
        lo=0.0,
        hi=1.0,
        doc="the nail's first level at most this fraction of the field's median",
    )
    field_level: float = param(
        0.05, lo=0.0, hi=1.0, doc="below this fraction of the 99th percentile: outside the field"
    )
    field_margin_px: float = param(
        8.0, unit="px", lo=0.0, hi=100.0, doc="the exposed field's soft edge, left out"
    )
    sign_ambiguous_below_deg: float = param(
        0.5, unit="deg", lo=0.0, hi=45.0, doc="below this tilt the two signs give one axis"
    )
    curve_tolerance: float = param(
        0.05, lo=0.0, hi=1.0, doc="areas this fraction beyond the curve's range are clipped"
    )
    refuse_ambiguous: bool = param(
        True, doc="refuse a shot whose tilt sign one image cannot tell (guidance needs one axis)"
    )


@dataclass(frozen=True, kw_only=True)
class RecoverySettings:
    """Every method's settings; a scenario's ``[recovery]`` table."""

    shot: ShotChecks = param(ShotChecks(), doc="the checks of every shot")
    model: ModelSettings = param(ModelSettings(), doc="the `model` method")
    frontoparallel: FrontoparallelSettings = param(
        FrontoparallelSettings(), doc="the `frontoparallel` method"
    )
    toolcurve: ToolcurveSettings = param(ToolcurveSettings(), doc="the `toolcurve` method")
