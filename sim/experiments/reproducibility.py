"""Is a seeded run the same on another machine?  The default run's per-hole errors, keyed by
what makes them machine-dependent.

The twin's shots are the same on every CPU (``sim.xray.blur``), but navigation's arithmetic is
not: OpenBLAS picks its kernels by CPU (the calibration's and the fits' normal equations) and
OpenCV its SIMD path (the recovery's blur, resampling and edge detection), and the ``model``
method's fit turns their last-bit differences into a few hundredths of a degree (it stops where
its path stalls on a cost surface that is rough below a pixel; docs/results.md, issue 14).  So a
run is pinned per :func:`numeric_fingerprint`: the BLAS kernels and OpenCV's dispatch level.

``python -m sim.experiments.reproducibility`` runs the default procedure and prints the
fingerprint and the figures as the JSON row ``tests/sim/procedure/default_run_pins.json`` holds.
"""

from __future__ import annotations

import json
import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering; must precede importing mujoco

OPENCV_LEVELS = ("AVX512-SKX", "AVX2", "AVX", "SSE4.2")
FIGURES = ("angular_error_deg", "entry_error_mm", "exit_error_mm")


def numeric_fingerprint() -> str:
    """``openblas:<kernels>;opencv:<highest SIMD level in use>`` of this process."""
    import cv2
    from threadpoolctl import threadpool_info

    kernels = sorted({str(i.get("architecture")) for i in threadpool_info() if "architecture" in i})
    features = cv2.getCPUFeaturesLine().split()
    level = next((f for f in OPENCV_LEVELS if f"*{f}" in features or f in features), "baseline")
    return f"openblas:{','.join(kernels) or 'none'};opencv:{level}"


def default_run_figures() -> dict[str, dict[str, float]]:
    """The default scenario's run (method ``model``, its seed): per hole the errors of
    :data:`FIGURES`."""
    from models.scenario import load_scenario
    from sim.procedure.trial import run_trial

    report = run_trial(load_scenario(), "model").report
    if report["status"] != "guided":
        raise RuntimeError(f"the default run was refused: {report['refusal_reason']}")
    return {h["name"]: {k: float(h[k]) for k in FIGURES} for h in report["holes"]}


def main() -> None:
    print(json.dumps({numeric_fingerprint(): default_run_figures()}, indent=1))


if __name__ == "__main__":
    main()
