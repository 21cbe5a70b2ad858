"""``distalnav bench loop``: closed-loop trials per second on one worker, and the 2-worker speed-up.

Both figures come from the sweep's own local pool (``sim.sweep.executors``): spawn-
started worker processes with one compute thread each, each warmed by one trial first (the
per-process C-arm calibration, robot registration and numba loads are a set-up cost, not the
loop's).  Then ``trials_per_worker x workers`` trials with distinct seeds are timed from the
first submit to the last result; trials per second = trials / that time.  The speed-up is the
2-worker rate over the 1-worker rate (goal >= 1.7; on a machine with fewer than 2 free cores it
cannot be met, so ``loop_cpu_count`` and the load average are reported with it).
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import time
from pathlib import Path

import numpy as np

from models.scenario import Scenario, load_scenario
from sim.sweep.executors import process_pool

WARMUP_SEED = 10**6


def _warm(scenario: Scenario, method: str) -> None:
    """Run one trial in this worker so its per-process set-up is done before timing."""
    from sim.procedure.trial import run_trial

    run_trial(scenario, method, seed=WARMUP_SEED)


def _trial_s(scenario: Scenario, method: str, seed: int) -> tuple[float, float]:
    """Wall and CPU time of one trial in a worker, seconds."""
    from sim.procedure.trial import run_trial

    start, cpu = time.perf_counter(), time.process_time()
    run_trial(scenario, method, seed=seed)
    return time.perf_counter() - start, time.process_time() - cpu


def loop_rate(scenario: Scenario, method: str, workers: int, trials: int) -> dict:
    """Trials per second of ``workers`` warmed workers over ``trials`` trials, and the per-trial
    wall and CPU times (s)."""
    pool = process_pool(workers, _warm, (scenario, method))
    try:
        start = time.perf_counter()
        futures = [pool.submit(_trial_s, scenario, method, seed) for seed in range(trials)]
        times = [f.result() for f in cf.as_completed(futures)]
        elapsed = time.perf_counter() - start
    finally:
        pool.shutdown()
    wall, cpu = zip(*times, strict=True)
    return {"trials_per_s": trials / elapsed, "elapsed_s": elapsed, "wall_s": wall, "cpu_s": cpu}


def guidance_cycle_ms_of(result) -> list[float]:
    """Compute time of every aiming and guiding cycle of a trial's controller, ms."""
    from navigation.guidance import State

    aiming = (State.AIMING, State.AIMED, State.DRILL_ALIGNED)
    return [c.compute_ms for c in result.controller.log.cycles if c.state in aiming]


def guidance_cycles_ms(scenario: Scenario, method: str, trials: int = 3) -> list[float]:
    """The controller's per-cycle compute (ms) over ``trials`` trials in this process (the
    issue's budget: <= 10 ms a cycle at tracker rate)."""
    from sim.procedure.trial import run_trial

    run_trial(scenario, method, seed=WARMUP_SEED)
    out: list[float] = []
    for seed in range(trials):
        out += guidance_cycle_ms_of(run_trial(scenario, method, seed=seed))
    return out


def bench_loop(
    trials_per_worker: int = 4, method: str = "oracle", scenario: str | Path | None = None
) -> dict:
    """Closed-loop throughput of the default scenario (or ``scenario``) with ``method``.

    Returns ``loop_trials_per_s`` (one worker), ``loop_trials_per_s_2_workers``,
    ``loop_speedup_2_workers`` and the context: method, trials, median wall and CPU time of a
    trial in s (CPU time that does not grow on 2 workers means the workers do not slow each
    other but for the cores they share), CPUs and load average.  ``oracle`` by default: it
    always completes the whole loop, so every timed trial does the same work (imaging,
    guidance, surgeon and scoring on the calibrated, registered set-up)."""
    case = load_scenario(scenario)
    load_before = os.getloadavg()[0]
    cycles = guidance_cycles_ms(case, method)
    one = loop_rate(case, method, 1, trials_per_worker)
    two = loop_rate(case, method, 2, 2 * trials_per_worker)
    return {
        "loop_trials_per_s": one["trials_per_s"],
        "loop_trials_per_s_2_workers": two["trials_per_s"],
        "loop_speedup_2_workers": two["trials_per_s"] / one["trials_per_s"],
        "loop_trial_median_s": float(np.median(one["wall_s"])),
        "loop_trial_median_s_2_workers": float(np.median(two["wall_s"])),
        "loop_trial_cpu_median_s": float(np.median(one["cpu_s"])),
        "loop_trial_cpu_median_s_2_workers": float(np.median(two["cpu_s"])),
        "guidance_cycle_median_ms": float(np.median(cycles)),
        "guidance_cycle_p99_ms": float(np.percentile(cycles, 99)),
        "guidance_cycles": len(cycles),
        "loop_method": method,
        "loop_trials_per_worker": trials_per_worker,
        "loop_cpu_count": os.cpu_count() or 0,
        "loop_load_average_before": load_before,
        "loop_load_average_after": os.getloadavg()[0],
    }
