"""The ellipse fit's analytic Jacobian against central differences."""

import numpy as np

from navigation.recovery.ellipse import orthogonal_distances, orthogonal_jacobian


def test_orthogonal_jacobian_matches_central_differences():
    rng = np.random.default_rng(0)
    points = rng.normal(0.0, 20.0, (60, 2)) + [100.0, 50.0]  # inside and outside
    params = np.array([100.0, 50.0, 19.0, 16.0, 0.4])
    step = 1e-6
    numeric = np.column_stack(
        [
            (orthogonal_distances(params + e, points) - orthogonal_distances(params - e, points))
            / (2 * step)
            for e in np.eye(5) * step
        ]
    )
    np.testing.assert_allclose(orthogonal_jacobian(params, points), numeric, atol=1e-6)
