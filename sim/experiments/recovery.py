"""Lateral shots of the twin with the truth of each distal hole's axis in the ``xray`` frame.

A case draws the nail's deformation from the documented distributions (Krettek: lateral
-4.5 +- 3.5 mm, dorsal -7.8 +- 5.8 mm, torsion 0.3 +- 0.7 deg; docs/models.md §2) and the C-arm's
angular and orbital rotations within +-``carm_range_deg`` of true lateral, renders the shot with
the scenario's dose and image chain, and keeps the true ``hole_<name>`` axes for scoring only.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from models.materials import load_attenuation_table
from models.nail import NailDeformation, hole_frames
from models.scenario import Scenario, load_scenario
from navigation.geometry import Axis, angle_between, invert, point_to_axis_distance
from sim.scene import build_scene
from sim.scene.leg import world_from_femur
from sim.xray.detector import expose
from sim.xray.render import XrayRenderer, world_from_xray

KRETTEK = {"lateral_mm": (-4.5, 3.5), "dorsal_mm": (-7.8, 5.8), "torsion_deg": (0.3, 0.7)}


@dataclass(frozen=True)
class RecoveryCase:
    """One shot and its truth (sim only)."""

    image: np.ndarray
    K: np.ndarray
    truth_xray: dict[str, Axis]
    deformation: NailDeformation
    angular_deg: float
    orbital_deg: float


def draw_deformation(rng: np.random.Generator) -> NailDeformation:
    """A deformation drawn from Krettek's means and standard deviations."""
    values = {key: rng.normal(mean, sd) for key, (mean, sd) in KRETTEK.items()}
    return NailDeformation(**values)


def case_scenario(base: Scenario, rng: np.random.Generator, carm_range_deg: float) -> Scenario:
    """The base scenario with a drawn deformation and C-arm rotation."""
    angular, orbital = rng.uniform(-carm_range_deg, carm_range_deg, 2)
    nail = replace(base.nail, deformation=draw_deformation(rng))
    carm = replace(base.carm, angular_deg=float(angular), orbital_deg=float(orbital))
    return replace(base, nail=nail, carm=carm)


def true_axes_xray(scene, data: mujoco.MjData) -> dict[str, Axis]:
    """Each hole's true axis (point at its centre, direction along the hole) in ``xray``, mm."""
    xray_from_femur = invert(world_from_xray(scene.model, data)) @ world_from_femur(
        scene.scenario.leg
    )
    frames = hole_frames(scene.parts.nail, scene.scenario.nail.deformation)
    return {
        name: Axis((xray_from_femur @ f)[:3, 3], (xray_from_femur @ f)[:3, 2])
        for name, f in frames.items()
    }


def make_cases(
    n: int, seed: int = 0, carm_range_deg: float = 10.0, base: Scenario | None = None
) -> list[RecoveryCase]:
    """``n`` seeded lateral shots with their truth."""
    base = base or load_scenario()
    rng = np.random.default_rng(seed)
    table = load_attenuation_table()
    renderer = None
    cases = []
    for _ in range(n):
        scenario = case_scenario(base, rng, carm_range_deg)
        scene = build_scene(scenario)
        data = scene.make_data()
        if renderer is None:
            renderer = XrayRenderer(scene.parts.carm, table, distortion=scenario.xray.distortion)
        image = expose(
            renderer.line_integrals(scene.model, data), scene.parts.carm, scenario.xray, rng
        )
        cases.append(
            RecoveryCase(
                image,
                scene.parts.carm.intrinsics(),
                true_axes_xray(scene, data),
                scenario.nail.deformation,
                scenario.carm.angular_deg,
                scenario.carm.orbital_deg,
            )
        )
    return cases


def axis_errors(estimate: Axis, truth: Axis) -> tuple[float, float]:
    """(angle in deg, distance in mm of the estimate from the true hole centre) of one axis."""
    angle = float(np.degrees(angle_between(estimate, truth)))
    return angle, float(point_to_axis_distance(truth.point_mm, estimate))


@dataclass(frozen=True)
class MethodScore:
    """A method over a set of cases: per-hole errors of its estimates and its refusals."""

    angle_deg: np.ndarray
    position_mm: np.ndarray
    refused: int
    cases: int
    reasons: tuple[str, ...]

    def false_positives(self, max_angle_deg: float = 1.0, max_position_mm: float = 1.0) -> int:
        """Estimates worse than the limits: each should have been a refusal."""
        bad = (self.angle_deg > max_angle_deg) | (self.position_mm > max_position_mm)
        return int(np.count_nonzero(bad))

    def summary(self) -> dict[str, float]:
        if len(self.angle_deg) == 0:
            return {"cases": self.cases, "refused": self.refused}
        return {
            "cases": self.cases,
            "refused": self.refused,
            "angle_mean_deg": float(self.angle_deg.mean()),
            "angle_p95_deg": float(np.percentile(self.angle_deg, 95)),
            "position_mean_mm": float(self.position_mm.mean()),
            "position_p95_mm": float(np.percentile(self.position_mm, 95)),
            "false_positives": self.false_positives(),
        }


def score_method(recover, cases: list) -> MethodScore:
    """Run ``recover(case) -> Recovery`` on every case and score its axes against the case's
    ``truth_xray`` (a :class:`RecoveryCase` or a :class:`TwoShotCase`)."""
    angles, positions, reasons, refused = [], [], [], 0
    for case in cases:
        result = recover(case)
        if not result.ok:
            refused += 1
            reasons.append(result.reason or "")
            continue
        for hole in result.holes:
            angle, position = axis_errors(hole.axis_xray, case.truth_xray[hole.name])
            angles.append(angle)
            positions.append(position)
    return MethodScore(np.array(angles), np.array(positions), refused, len(cases), tuple(reasons))


# --- sweeps and the adversarial set ---------------------------------------------------------------


def _no_distortion(base: Scenario | None) -> Scenario:
    base = base or load_scenario()
    return replace(base, xray=replace(base.xray, distortion=False))


def recover_by_name(method: str, nail, size_px: tuple[int, int] = (1024, 1024)):
    """``recover(image, K) -> Recovery`` for ``method`` (``model`` or ``frontoparallel``)."""
    from navigation.recovery import recover_frontoparallel, recover_model

    if method == "model":
        return lambda image, K: recover_model(image, K, nail, size_px=size_px)
    if method == "frontoparallel":
        return lambda image, K: recover_frontoparallel(image, K, None, nail, size_px=size_px)
    raise ValueError(f"unknown method {method!r}: model or frontoparallel")


def run_recovery_sweep(
    n: int,
    seed: int = 0,
    method: str = "model",
    carm_range_deg: float = 10.0,
    base: Scenario | None = None,
    batch: int = 25,
) -> dict:
    """``n`` seeded shots (C-arm within +-``carm_range_deg`` of lateral, Krettek deformations, the
    scenario's dose, no intensifier distortion) scored per hole against the truth.

    Returns the :meth:`MethodScore.summary` figures plus ``seconds_per_shot`` and the refusal
    reasons; rendered in batches of ``batch`` shots (seeds ``seed, seed + 1, ...``) to bound
    memory.
    """
    from models.catalogue import load_part

    base = _no_distortion(base)
    recover = recover_by_name(method, load_part("nails", base.nail.design))
    angles, positions, reasons, refused, seconds = [], [], [], 0, 0.0
    for k, start in enumerate(range(0, n, batch)):
        cases = make_cases(min(batch, n - start), seed + k, carm_range_deg, base)
        t0 = time.perf_counter()
        score = score_method(lambda case: recover(case.image, case.K), cases)
        seconds += time.perf_counter() - t0
        angles.append(score.angle_deg)
        positions.append(score.position_mm)
        reasons.extend(score.reasons)
        refused += score.refused
    total = MethodScore(np.concatenate(angles), np.concatenate(positions), refused, n, ())
    summary = total.summary()
    summary |= {"method": method, "seed": seed, "carm_range_deg": carm_range_deg}
    summary |= {"seconds_per_shot": seconds / n, "holes_scored": int(total.angle_deg.size)}
    summary["refusal_reasons"] = sorted(set(reasons))
    return summary


ADVERSARIAL_KINDS = (
    "out_of_view",
    "drill_over_hole",
    "robot_over_hole",
    "blank",
    "saturated",
    "wrong_size",
    "other_nail",
    "other_holes",
    "blurred",
)


@dataclass(frozen=True)
class AdversarialCase:
    """A shot that must be refused or answered within 1 deg / 1 mm (``truth_xray`` may be
    empty: then any answer is a false positive)."""

    kind: str
    image: np.ndarray
    K: np.ndarray
    truth_xray: dict[str, Axis]


def _pixel_rays(K: np.ndarray, size: int) -> np.ndarray:
    vv, uu = np.mgrid[0:size, 0:size].astype(np.float64)
    rays = np.linalg.solve(K, np.stack([uu.ravel(), vv.ravel(), np.ones(uu.size)]))
    return (rays / np.linalg.norm(rays, axis=0)).T


def _steel_cylinder(K, size, centre, axis, radius, half_length, mu) -> np.ndarray:
    """Line integrals (H, W) of a steel cylinder (centre, axis in ``xray``, mm) over the shot."""
    from models.raycast import cylinder_interval

    z = axis / np.linalg.norm(axis)
    x = np.cross(z, [1.0, 0.0, 0.0])
    x = x if np.linalg.norm(x) > 1e-6 else np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    local = np.column_stack([x, np.cross(z, x), z])  # xray_from_local rotation
    dirs = _pixel_rays(K, size) @ local
    origins = np.broadcast_to(-(local.T @ centre), dirs.shape)
    near, far = cylinder_interval(origins, dirs, radius, half_length)
    return (mu * np.maximum(far - near, 0.0)).reshape(size, size)


def adversarial_cases(
    seed: int = 0, per_kind: int = 6, base: Scenario | None = None
) -> list[AdversarialCase]:
    """``per_kind`` shots of each of :data:`ADVERSARIAL_KINDS` (C-arm within +-10 deg):

    - ``out_of_view``: the C-arm slid 300 mm along the table, no nail in the shot;
    - ``drill_over_hole``: a 4.2 mm steel drill bit across the line of sight of a hole, 80 mm
      in front of it; ``robot_over_hole``: a 15 mm steel rod (the robot's arm) likewise;
    - ``blank`` (uniform), ``saturated`` (80 % of the pixels at 65535), ``wrong_size`` (the
      shot resampled to 768 px);
    - ``other_nail``: a 9 mm nail (holes 4.2 mm) where the design is 11 mm; ``other_holes``:
      the 11 mm nail with 6.5 mm holes;
    - ``blurred``: the shot blurred by 3 px (motion), which the design's model cannot fit.
    """
    import cv2

    import sim.scene.builder as builder
    from models.catalogue import load_part

    base = _no_distortion(base)
    rng = np.random.default_rng(seed)
    table = load_attenuation_table()
    steel = table.mu_per_mm("steel")
    out: list[AdversarialCase] = []
    renderer = None

    def shoot(scenario, nail_override=None, extra=None):
        nonlocal renderer
        original = builder.parts
        if nail_override is not None:
            builder.parts = lambda s: replace(original(s), nail=nail_override)
        try:
            scene = build_scene(scenario)
        finally:
            builder.parts = original
        data = scene.make_data()
        if renderer is None:
            renderer = XrayRenderer(scene.parts.carm, table, distortion=False)
        integrals = renderer.line_integrals(scene.model, data)
        K = scene.parts.carm.intrinsics()
        truth = true_axes_xray(scene, data)
        if extra is not None:
            integrals = integrals + extra(K, integrals.shape[0], truth).astype(integrals.dtype)
        image = expose(integrals, scene.parts.carm, scenario.xray, rng)
        return image, K, truth

    design = load_part("nails", base.nail.design)
    thin = replace(
        design,
        diameter_mm=9.0,
        holes=tuple(replace(h, diameter_mm=4.2) for h in design.holes),
    )
    wide_holes = replace(design, holes=tuple(replace(h, diameter_mm=6.5) for h in design.holes))

    def occluder(radius):
        def extra(K, size, truth):
            names = sorted(truth)
            axis = truth[names[rng.integers(len(names))]]
            centre = axis.point_mm * (1.0 - 80.0 / np.linalg.norm(axis.point_mm))
            direction = np.cross(axis.point_mm, [0.0, 1.0, 0.3])
            return _steel_cylinder(K, size, centre, direction, radius, 60.0, steel)

        return extra

    for kind in ADVERSARIAL_KINDS:
        for _ in range(per_kind):
            scenario = case_scenario(base, rng, 10.0)
            if kind == "out_of_view":
                carm = replace(scenario.carm, slide_mm=scenario.carm.slide_mm + 300.0)
                image, K, _ = shoot(replace(scenario, carm=carm))
                out.append(AdversarialCase(kind, image, K, {}))
            elif kind in ("drill_over_hole", "robot_over_hole"):
                radius = 2.1 if kind == "drill_over_hole" else 7.5
                image, K, truth = shoot(scenario, extra=occluder(radius))
                out.append(AdversarialCase(kind, image, K, truth))
            elif kind in ("blank", "saturated", "wrong_size", "blurred"):
                image, K, truth = shoot(scenario)
                if kind == "blank":
                    image = np.full_like(image, int(np.median(image)))
                    truth = {}
                elif kind == "saturated":
                    flat = image.reshape(-1).copy()
                    flat[rng.random(flat.size) < 0.8] = 65535
                    image = flat.reshape(image.shape)
                    truth = {}
                elif kind == "wrong_size":
                    image = cv2.resize(image, (768, 768), interpolation=cv2.INTER_AREA)
                    truth = {}
                else:
                    blurred = cv2.GaussianBlur(image.astype(np.float32), (0, 0), 3.0)
                    image = np.clip(np.rint(blurred), 0, 65535).astype(np.uint16)
                out.append(AdversarialCase(kind, image, K, truth))
            else:
                other = thin if kind == "other_nail" else wide_holes
                image, K, truth = shoot(scenario, nail_override=other)
                out.append(AdversarialCase(kind, image, K, truth))
    return out


def run_adversarial(method: str = "model", seed: int = 0, per_kind: int = 6) -> dict:
    """Every :func:`adversarial_cases` shot through ``method``: per kind, how many were refused
    and how many answers were false positives (an answer where there is no truth, or an axis
    past 1 deg or 1 mm)."""
    from models.catalogue import load_part

    base = _no_distortion(None)
    recover = recover_by_name(method, load_part("nails", base.nail.design))
    rows: dict[str, dict] = {}
    for case in adversarial_cases(seed, per_kind, base):
        row = rows.setdefault(case.kind, {"shots": 0, "refused": 0, "false_positives": 0})
        row["shots"] += 1
        result = recover(case.image, case.K)
        if not result.ok:
            row["refused"] += 1
            continue
        if not case.truth_xray:
            row["false_positives"] += 1
            continue
        errors = [axis_errors(h.axis_xray, case.truth_xray[h.name]) for h in result.holes]
        row["false_positives"] += int(any(a > 1.0 or d > 1.0 for a, d in errors))
    total = {key: sum(r[key] for r in rows.values()) for key in ("shots", "refused")}
    total["false_positives"] = sum(r["false_positives"] for r in rows.values())
    return {"method": method, "seed": seed, "kinds": rows, **total}


@dataclass(frozen=True)
class TwoShotCase:
    """Two shots of one scene from two C-arm poses, the second's pose from the first and the
    truth in the first shot's ``xray`` frame (sim only)."""

    first: RecoveryCase
    image2: np.ndarray
    xray2_from_xray1: np.ndarray

    @property
    def truth_xray(self) -> dict[str, Axis]:
        """The holes' true axes in the first shot's ``xray`` frame, mm."""
        return self.first.truth_xray


def make_two_shot_cases(
    n: int,
    seed: int = 0,
    carm_range_deg: float = 10.0,
    second_angular_deg: float = 15.0,
    base: Scenario | None = None,
) -> list[TwoShotCase]:
    """``n`` seeded pairs: the first shot as :func:`make_cases`, the second with the C-arm's
    angular rotation ``second_angular_deg`` away from the first, across true lateral (so both
    stay within +-15 deg of it, where the hole detector works); the relative pose is exact
    (the tracker's error is not added)."""
    base = _no_distortion(base)
    rng = np.random.default_rng(seed)
    table = load_attenuation_table()
    renderer = None
    out = []
    for _ in range(n):
        scenario = case_scenario(base, rng, carm_range_deg)
        shots = []
        side = -1.0 if scenario.carm.angular_deg >= 0 else 1.0
        for extra in (0.0, side * second_angular_deg):
            carm = replace(scenario.carm, angular_deg=scenario.carm.angular_deg + extra)
            scene = build_scene(replace(scenario, carm=carm))
            data = scene.make_data()
            if renderer is None:
                renderer = XrayRenderer(scene.parts.carm, table, distortion=False)
            image = expose(
                renderer.line_integrals(scene.model, data), scene.parts.carm, scenario.xray, rng
            )
            shots.append((image, world_from_xray(scene.model, data), scene, data))
        (image1, w_x1, scene1, data1), (image2, w_x2, _, _) = shots
        first = RecoveryCase(
            image1,
            scene1.parts.carm.intrinsics(),
            true_axes_xray(scene1, data1),
            scenario.nail.deformation,
            scenario.carm.angular_deg,
            scenario.carm.orbital_deg,
        )
        out.append(TwoShotCase(first, image2, invert(w_x2) @ w_x1))
    return out


def run_two_shot_sweep(
    n: int, seed: int = 0, second_angular_deg: float = 15.0, batch: int = 20
) -> dict:
    """:func:`make_two_shot_cases` through :func:`recover_model_two_shots`, scored per hole
    against the truth in the first shot's frame (the :meth:`MethodScore.summary` figures)."""
    from models.catalogue import load_part
    from navigation.recovery.twoshot import recover_model_two_shots

    base = _no_distortion(None)
    nail = load_part("nails", base.nail.design)

    def recover(pair: TwoShotCase):
        c = pair.first
        return recover_model_two_shots(
            c.image, c.K, nail, pair.image2, c.K, pair.xray2_from_xray1, size_px=(1024, 1024)
        )

    angles, positions, reasons, refused, seconds = [], [], [], 0, 0.0
    for k, start in enumerate(range(0, n, batch)):
        pairs = make_two_shot_cases(min(batch, n - start), seed + k, 10.0, second_angular_deg)
        t0 = time.perf_counter()
        score = score_method(recover, pairs)
        seconds += time.perf_counter() - t0
        angles.append(score.angle_deg)
        positions.append(score.position_mm)
        reasons.extend(score.reasons)
        refused += score.refused
    total = MethodScore(np.concatenate(angles), np.concatenate(positions), refused, n, ())
    summary = total.summary() | {"shots": 2, "second_angular_deg": second_angular_deg}
    summary |= {"seconds_per_pair": seconds / n, "refusal_reasons": sorted(set(reasons))}
    return summary
