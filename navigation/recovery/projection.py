"""The nail design's projection around one hole, and its derivatives with respect to the pose.

The modelled piece is a straight cylinder of the nail's radius ``R`` and half-length ``H`` along
``hole`` x, minus the hole's cylinder of radius ``r`` along ``hole`` z (through the whole nail;
its caps lie outside the nail and never count).  For each X-ray ray (from the source, the
``xray`` origin, along a unit direction ``d``) :func:`piece_lengths` gives the length ``L`` (mm)
of the ray inside the piece and, optionally, ``dL/d(tau, omega)``: the derivative for a rigid
motion of the piece by a translation ``tau`` (mm, ``xray`` axes) and a rotation ``omega`` (rad,
``xray`` axes) about the hole centre, i.e. ``R <- exp(omega) R, p <- p + tau`` for
``xray_from_hole = [R p]``.

The derivative comes from the surfaces: where a ray enters or leaves through a surface of unit
normal ``n`` at the local point ``q``, the entry/exit parameter ``t`` moves by
``(n . (tau' + omega' x q)) / (n . d')`` for the motion expressed in the local frame (primes), which
is ``R n / (n . d')`` for ``tau`` and ``R (q x n) / (n . d')`` for ``omega``.  ``L`` is the nail's
chord minus its overlap with the hole's chord, so its derivative adds and subtracts the active
ends' derivatives.  The ray lengths agree with ``models.raycast`` (``cylinder_interval`` and
``difference_length``), the twin renderer's core, to rounding (``tests/navigation/recovery``).

The kernel is compiled with numba (cached); rays are (N, 3) float64 in the ``xray`` frame.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["piece_lengths"]

_GRAZING = 1e-9  # |n . d| (unit n) below this: the ray grazes the surface; its end does not move


@numba.njit(cache=True, inline="always")
def _cylinder(o0, o1, d0, d1, radius):
    """Entry and exit of the 2-D ray ``o + t d`` in the disc of ``radius`` (inf, -inf: a miss)."""
    a = d0 * d0 + d1 * d1
    if a <= 0.0:
        if o0 * o0 + o1 * o1 <= radius * radius:
            return -math.inf, math.inf
        return math.inf, -math.inf
    b = o0 * d0 + o1 * d1
    c0 = o0 - b / a * d0
    c1 = o1 - b / a * d1
    disc = radius * radius - (c0 * c0 + c1 * c1)
    if disc <= 0.0:
        return math.inf, -math.inf
    root = math.sqrt(a * disc)
    return (-b - root) / a, (-b + root) / a


@numba.njit(cache=True, inline="always")
def _add_end(out, i, sign, norm, n0, n1, n2, q0, q1, q2, d0, d1, d2):
    """out[i] += sign * [n, q x n] / (n . d) (local frame) for an interval end on a surface of
    normal ``n`` (any length; ``norm`` its length, for the grazing test) at ``q``."""
    nd = n0 * d0 + n1 * d1 + n2 * d2
    if abs(nd) < _GRAZING * norm:
        return
    f = sign / nd
    out[i, 0] += f * n0
    out[i, 1] += f * n1
    out[i, 2] += f * n2
    out[i, 3] += f * (q1 * n2 - q2 * n1)
    out[i, 4] += f * (q2 * n0 - q0 * n2)
    out[i, 5] += f * (q0 * n1 - q1 * n0)


@numba.njit(cache=True, inline="always")
def _add_nail_end(out, i, sign, t, side, o, d, nail_radius):
    """The derivative of a nail-interval end: on the side (normal (0, y, z)) or a cap (+-x)."""
    q0, q1, q2 = o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]
    if side:
        _add_end(out, i, sign, nail_radius, 0.0, q1, q2, q0, q1, q2, d[0], d[1], d[2])
    else:
        _add_end(out, i, sign, 1.0, 1.0 if q0 > 0 else -1.0, 0.0, 0.0, q0, q1, q2, d[0], d[1], d[2])


@numba.njit(cache=True, inline="always")
def _add_hole_end(out, i, sign, t, o, d, hole_radius):
    q0, q1, q2 = o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]
    _add_end(out, i, sign, hole_radius, q0, q1, 0.0, q0, q1, q2, d[0], d[1], d[2])


@numba.njit(cache=True)
def _lengths(dirs, rot, pos, nail_radius, half_length, hole_radius, want_jacobian, length, jac):
    n = dirs.shape[0]
    # the source in the local frame: o = -R^T p
    o = np.empty(3)
    for k in range(3):
        o[k] = -(rot[0, k] * pos[0] + rot[1, k] * pos[1] + rot[2, k] * pos[2])
    d = np.empty(3)
    for i in range(n):
        for k in range(3):
            d[k] = rot[0, k] * dirs[i, 0] + rot[1, k] * dirs[i, 1] + rot[2, k] * dirs[i, 2]
        if want_jacobian:
            for k in range(6):
                jac[i, k] = 0.0
        # the nail: side (y, z) within the caps |x| <= half_length
        nn, nf = _cylinder(o[1], o[2], d[1], d[2], nail_radius)
        side_near, side_far = True, True
        if d[0] != 0.0:
            t1 = (-half_length - o[0]) / d[0]
            t2 = (half_length - o[0]) / d[0]
            cn, cf = min(t1, t2), max(t1, t2)
            if cn > nn:
                nn, side_near = cn, False
            if cf < nf:
                nf, side_far = cf, False
        elif abs(o[0]) > half_length:
            nf = -math.inf
        if not nf > nn:
            length[i] = 0.0
            continue
        total = nf - nn
        if want_jacobian:
            _add_nail_end(jac, i, 1.0, nf, side_far, o, d, nail_radius)
            _add_nail_end(jac, i, -1.0, nn, side_near, o, d, nail_radius)
        hn, hf = _cylinder(o[0], o[1], d[0], d[1], hole_radius)
        lo, hi = max(nn, hn), min(nf, hf)
        if hi > lo:
            total -= hi - lo
            if want_jacobian:
                if hf < nf:
                    _add_hole_end(jac, i, -1.0, hf, o, d, hole_radius)
                else:
                    _add_nail_end(jac, i, -1.0, nf, side_far, o, d, nail_radius)
                if hn > nn:
                    _add_hole_end(jac, i, 1.0, hn, o, d, hole_radius)
                else:
                    _add_nail_end(jac, i, 1.0, nn, side_near, o, d, nail_radius)
        length[i] = total
        if want_jacobian:  # local [n, q x n] / (n . d) -> xray axes: each 3-block rotated by R
            for block in (0, 3):
                a, b, c = jac[i, block], jac[i, block + 1], jac[i, block + 2]
                for k in range(3):
                    jac[i, block + k] = rot[k, 0] * a + rot[k, 1] * b + rot[k, 2] * c


def piece_lengths(
    dirs: np.ndarray,
    xray_from_hole: np.ndarray,
    nail_radius_mm: float,
    half_length_mm: float,
    hole_radius_mm: float,
    jacobian: bool = False,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Ray lengths through the nail piece minus its hole, and their pose derivatives.

    Parameters
    ----------
    dirs : (N, 3) float64
        Unit ray directions from the source, ``xray`` frame.
    xray_from_hole : (4, 4)
        Pose of the hole frame (z the hole axis, x along the nail), mm.
    nail_radius_mm, half_length_mm, hole_radius_mm : float
        The piece: nail radius, half-length along hole x, hole radius, mm.
    jacobian : bool
        Also return the derivatives.

    Returns
    -------
    length : (N,) ndarray
        mm.
    jac : (N, 6) ndarray or None
        ``dL / d(tau_x, tau_y, tau_z, omega_x, omega_y, omega_z)``, mm/mm and mm/rad, for the
        motion in ``xray`` axes about the hole centre (see the module docstring).
    """
    dirs = np.ascontiguousarray(dirs, dtype=np.float64)
    rot = np.ascontiguousarray(xray_from_hole[:3, :3], dtype=np.float64)
    pos = np.ascontiguousarray(xray_from_hole[:3, 3], dtype=np.float64)
    length = np.empty(dirs.shape[0])
    jac = np.empty((dirs.shape[0], 6)) if jacobian else np.empty((1, 6))
    _lengths(
        dirs,
        rot,
        pos,
        float(nail_radius_mm),
        float(half_length_mm),
        float(hole_radius_mm),
        jacobian,
        length,
        jac,
    )
    return length, (jac if jacobian else None)
