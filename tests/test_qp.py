"""The QP backends on the same SlackQP instances: feasible, equally optimal, honest statuses."""

from __future__ import annotations

import numpy as np
import pytest

from cbmc.qp import SlackQP, SolveOutcome, make_backend
from cbmc.qp.slack_qp import INF

BACKENDS = ["osqp", "daqp", "proxqp", "qpsolvers:osqp", "qpsolvers:proxqp"]
# ProxQP 0.8 stops early on some of these QPs (mu = 1e-3 makes the c_dot part of the cost tiny):
# "solved" at eps_abs 1e-9 with c_dot off by up to 1e-4 here, so its costs agree to ~1.5 %.
COST_RTOL = {"proxqp": 3e-2, "qpsolvers:proxqp": 3e-2}
TIGHT = {
    "osqp": {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 100_000},
    "proxqp": {"eps_abs": 1e-9},
}


def random_qp(rng: np.random.Generator, m: int = 7, p: int = 6, k: int = 6) -> SlackQP:
    weights = np.concatenate([np.full(m, 1e-3), rng.uniform(0.5, 10.0, p) + 1e-3])
    qp = SlackQP(m, p, k, weights)
    qp.J[:] = rng.normal(size=(p, m))
    qp.G[:] = rng.normal(size=(k, m))
    centre = rng.uniform(-1.0, 1.0, p)
    qp.task_lower[:] = centre - rng.uniform(0.0, 0.05, p)
    qp.task_upper[:] = centre + rng.uniform(0.0, 0.05, p)
    qp.hard_lower[:] = -rng.uniform(0.1, 1.0, k)
    qp.hard_upper[:] = rng.uniform(0.1, 1.0, k)
    qp.box_lower[:] = -rng.uniform(0.0, 2.0, m)
    qp.box_upper[:] = rng.uniform(0.0, 2.0, m)
    return qp


def test_layout_views_share_storage():
    """J, G and every named bound are views into the two arrays that the backends read: A
    = [[G, 0], [J, I]] and bounds = [lower; upper] over [box; hard; task]."""
    qp = SlackQP(3, 2, 1, np.ones(5))
    qp.J[:] = [[1, 2, 3], [4, 5, 6]]
    qp.G[:] = [[7, 8, 9]]
    np.testing.assert_array_equal(qp.A, [[7, 8, 9, 0, 0], [1, 2, 3, 1, 0], [4, 5, 6, 0, 1]])
    qp.box_lower[:], qp.hard_upper[:], qp.task[:] = -1.0, 2.0, [[-3.0, -4.0], [3.0, 4.0]]
    np.testing.assert_array_equal(qp.lower, [-1, -1, -1, -INF, -3, -4])
    np.testing.assert_array_equal(qp.upper, [INF, INF, INF, 2, 3, 4])
    assert qp.bounds.flags.c_contiguous and qp.A.flags.c_contiguous
    s = np.array([1.0, 0.0, 0.0, 0.5, 0.0])
    # [c_dot; G c_dot; J c_dot + eps] = [1, 0, 0, 7, 1.5, 4]: only the hard row is outside
    assert qp.violation(s) == pytest.approx(5.0)  # G c_dot = 7 > 2


def test_backends_agree_on_random_instances():
    rng = np.random.default_rng(0)
    for _ in range(30):
        qp = random_qp(rng)
        reference, outcome = make_backend("daqp", qp).solve()
        assert outcome is SolveOutcome.SOLVED
        assert qp.violation(reference) < 1e-6
        best = qp.cost(reference)
        for name in BACKENDS:
            options = TIGHT.get(name.removeprefix("qpsolvers:"), {})
            s, outcome = make_backend(name, qp, **options).solve()
            assert outcome is SolveOutcome.SOLVED, name
            assert qp.violation(s) < 1e-5, name
            assert qp.cost(s) == pytest.approx(best, rel=COST_RTOL.get(name, 1e-4)), name


@pytest.mark.parametrize(
    "name, expected",
    [
        ("osqp", SolveOutcome.INFEASIBLE),
        ("daqp", SolveOutcome.INFEASIBLE),
        ("proxqp", SolveOutcome.FAILED),  # its infeasibility test is set strict: see backend
    ],
)
def test_infeasible_hard_set_is_reported(name, expected):
    rng = np.random.default_rng(1)
    qp = random_qp(rng, k=7)
    qp.G[:] = np.eye(7)
    qp.box_upper[:] = 0.5
    qp.hard_lower[:] = 1.0  # c_dot >= 1 and c_dot <= 0.5: no solution
    qp.hard_upper[:] = 2.0
    s, outcome = make_backend(name, qp).solve()
    assert s is None and outcome is expected
