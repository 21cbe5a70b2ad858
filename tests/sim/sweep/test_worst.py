from sim.sweep.worst import badness, worst_indices


def _row(trial, status, *errors):
    holes = [{"angular_error_deg": e} for e in errors]
    return {"trial": trial, "status": status, "holes": holes}


def test_worst_are_refusals_then_the_largest_errors():
    rows = [
        _row(0, "guided", 0.1, 0.2),
        _row(1, "guided", 0.9, 0.1),
        _row(2, "refused", None, None),
        _row(3, "guided", 0.5, 0.4),
    ]
    assert worst_indices(rows, 3) == [2, 1, 3]
    assert badness(rows[0]) == 0.2
