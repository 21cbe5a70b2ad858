"""One nail piece fitted to several tracked shots at once: one pose, each view its own background.

A hole's pose is kept in the first shot's ``xray`` frame (``xray1``); view ``v`` sees it at
``xray_v_from_xray1 @ xray1_from_hole``, with ``xray_v_from_xray1`` known from the tracked C-arm
marker (``inv(tracker_from_xray_v) @ tracker_from_xray1``).  A motion ``(tau, omega)`` of the
piece in ``xray1`` axes about the hole centre is ``(R_v tau, R_v omega)`` in ``xray_v`` axes, so
each view's pose columns (:mod:`navigation.recovery.piecefit`) map by ``blockdiag(R_v, R_v)``.
The unknowns are the pose (6) and, per view, the extras and background coefficients; the cost
is the sum of the views' Poisson deviances, minimised by the same Levenberg-Marquardt.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models.recovery_settings import PieceFitSettings
from navigation.recovery.piecefit import (
    FitState,
    PieceModel,
    Roi,
    evaluate,
    extra_bounds,
    extra_names,
    initial_background,
    initial_extras,
    moved,
    prior_terms,
)

__all__ = ["View", "ViewsFit", "fit_piece_views"]


@dataclass(frozen=True)
class View:
    """One shot's region of interest and its pose relative to the first shot (4, 4)."""

    roi: Roi
    xray_from_xray1: np.ndarray


@dataclass(frozen=True)
class ViewsFit:
    """The joint fit: ``xray1_from_hole`` (4, 4), total deviance, per-view chi, iterations."""

    xray1_from_hole: np.ndarray
    cost: float
    chis: tuple[float, ...]
    iterations: int


def _states(pose1, views, extras, betas):
    return [
        FitState(view.xray_from_xray1 @ pose1, e, b)
        for view, e, b in zip(views, extras, betas, strict=True)
    ]


def fit_piece_views(
    views: list[View],
    start: np.ndarray,
    piece: PieceModel,
    settings: PieceFitSettings | None = None,
) -> ViewsFit:
    """The pose (in ``xray1``) of the nail piece that best explains every view, from ``start``;
    twice one view's ``settings.max_iterations`` at most."""
    fit = settings or PieceFitSettings()
    max_iterations, stop = 2 * fit.max_iterations, fit.stop_decrease_noise_var
    pose = np.asarray(start, dtype=np.float64).copy()
    n_extra = len(extra_names())
    extras = [initial_extras(piece) for _ in views]
    betas = [initial_background(v.roi, v.xray_from_xray1 @ pose, piece) for v in views]
    limits = extra_bounds(piece)
    bounds = [limits[name] for name in extra_names()]
    widths = [n_extra + b.size for b in betas]
    n_params = 6 + sum(widths)

    def evaluate_views(pose, extras, betas, jacobian):
        rows, jacs, cost = [], [], 0.0
        offset = 6
        for view, state, width in zip(
            views, _states(pose, views, extras, betas), widths, strict=True
        ):
            r, jac, c = evaluate(view.roi, state, piece, jacobian)
            prior, prior_jac = prior_terms(state.extras, piece)
            cost += c + float(prior @ prior)
            rows.extend([r, prior])
            if jacobian:
                rot = view.xray_from_xray1[:3, :3]
                full = np.zeros((r.size + prior.size, n_params))
                full[: r.size, :3] = jac[:, :3] @ rot
                full[: r.size, 3:6] = jac[:, 3:6] @ rot
                full[: r.size, offset : offset + width] = jac[:, 6:]
                full[r.size :, offset : offset + n_extra] = prior_jac
                jacs.append(full)
            offset += width
        r = np.concatenate(rows)
        return r, (np.vstack(jacs) if jacobian else None), cost

    def stepped(step):
        new_pose = moved(pose, step[:6])
        new_extras, new_betas, offset = [], [], 6
        for e, b in zip(extras, betas, strict=True):
            e = e + step[offset : offset + n_extra]
            for j, (lo, hi) in enumerate(bounds):
                e[j] = min(max(e[j], lo), hi)
            new_extras.append(e)
            new_betas.append(b + step[offset + n_extra : offset + n_extra + b.size])
            offset += n_extra + b.size
        return new_pose, new_extras, new_betas

    r, jac, cost = evaluate_views(pose, extras, betas, True)
    lam, iterations = 1e-3, 1
    while iterations < max_iterations:
        a = jac.T @ jac
        g = jac.T @ r
        diag = np.diag(np.maximum(np.diag(a), 1e-12))
        decrease = 0.0
        while iterations < max_iterations and lam < 1e12:
            step = np.linalg.solve(a + lam * diag, -g)
            if -(2.0 * g @ step + step @ a @ step) < 0.5 * stop:
                break
            trial = stepped(step)
            _, _, new_cost = evaluate_views(*trial, False)
            iterations += 1
            if new_cost < cost:
                decrease = cost - new_cost
                (pose, extras, betas), cost = trial, new_cost
                lam = max(lam / 3.0, fit.lambda_min)
                break
            lam *= 10.0
        if decrease < stop:
            break
        r, jac, cost = evaluate_views(pose, extras, betas, True)
    chis, start_row = [], 0
    for view, extra in zip(views, extras, strict=True):
        part = r[start_row : start_row + view.roi.n_px]
        chis.append(float(np.sqrt(np.mean(part**2))))
        start_row += view.roi.n_px + prior_terms(extra, piece)[0].size
    return ViewsFit(pose, float(cost), tuple(chis), iterations)
