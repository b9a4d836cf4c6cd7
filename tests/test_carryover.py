"""Learning carried over from goal to goal: the correction GP against its own formulas and a known field, and
the teach policy on plants whose response to a virtual goal is known exactly."""

from __future__ import annotations

import numpy as np
from scipy import linalg
from scipy.optimize import approx_fprime

from cell.blas import one_blas_thread
from cell.learn import TargetTolerance
from cell.learn.carryover import INPUT_SCALE, CorrectionModel, _GP, tolerance_vector
from cell.learn.teach import Teacher, TeachOptions

from conftest import hand_model
from fakes import fake_plan

TOL = TargetTolerance()
PLACE = TeachOptions().placement


def field(z: np.ndarray) -> np.ndarray:
    """A correction that drifts smoothly over a row of nests 1 m below the pivot: a trend in x and a bend."""
    x = z[0]
    return np.array([-0.040 - 0.004 * x, 0.012 * x + 0.002 * np.sin(3 * x), np.radians(3.5 + 1.5 * x), -0.01 + 0.005 * x])


def row_of_goals(n: int) -> np.ndarray:
    x = np.linspace(-1.5, -0.4, n)
    return np.stack([x, np.full(n, -0.98), np.full(n, np.pi), -5.0 - 0.3 * x], axis=1)


class FieldPlant:
    """A thrower whose plant shifts every goal by ``field``: planned for ẑ, the part goes to z with ẑ − z = c(z)."""

    def __init__(self):
        self.throws = 0

    def __call__(self, plan, trial):
        from cell.learn import Observation

        self.throws += 1
        v = np.asarray(plan.goal, float)
        z = v.copy()
        for _ in range(50):  # z = v − c(z), a contraction for this gentle field
            z = v - field(z)
        return Observation(True, z, np.full(4, 1e-6), z, "held")


def test_the_posterior_is_the_textbook_one_and_the_gradient_is_right():
    rng = np.random.default_rng(3)
    X, y, var = rng.normal(size=(9, 4)), rng.normal(size=9), np.full(9, 1e-4)
    gp = _GP(0.7, 0.4, 0.9, np.array([0.8, 1.2, 1.0, 2.0]), 0.05)
    gp.set_data(X, y, var)
    x = rng.normal(size=4)
    # direct: K = c² + w² (x − x̄)(x' − x̄) + s² exp(...), mean k*ᵀ (K + Σ)⁻¹ y, var k** − k*ᵀ (K + Σ)⁻¹ k*
    ell, centre = np.array([0.8, 1.2, 1.0, 2.0]), X.mean(axis=0)

    def k(a, b):
        return 0.49 + 0.16 * (a - centre) @ (b - centre) + 0.81 * np.exp(-0.5 * np.sum(((a - b) / ell) ** 2))

    K = np.array([[k(a, b) for b in X] for a in X]) + np.diag(var + 0.05**2)
    ks = np.array([k(x, b) for b in X])
    mean, std = gp.predict(x)
    assert np.isclose(mean, ks @ linalg.solve(K, y), rtol=1e-10)
    assert np.isclose(std, np.sqrt(k(x, x) - ks @ linalg.solve(K, ks)), rtol=1e-8)
    p = gp.params + rng.normal(scale=0.3, size=7)
    value, grad = gp.objective(p)
    assert np.allclose(grad, approx_fprime(p, lambda q: gp.objective(q)[0], 1e-7), rtol=1e-4, atol=1e-5)


def test_a_smooth_field_is_predicted_and_the_uncertainty_says_where():
    model = CorrectionModel(TOL)
    goals = row_of_goals(12)
    for g in goals[:-3]:  # throws near each goal: planned for the right virtual goal, they landed there
        model.add(g + field(g), g, np.full(4, 1e-5))
    model.fit()
    inside = model.predict(0.5 * (goals[3] + goals[4]))  # between two taught goals
    beyond = model.predict(goals[-1])  # past the last one: the trend carries it
    far = model.predict(np.array([1.2, -0.98, np.pi, -5.4]))  # the other side of the cell
    tol = tolerance_vector(TOL)
    assert np.all(np.abs(inside.mean - field(inside.goal)) < 0.5 * tol)
    assert np.all(np.abs(beyond.mean - field(beyond.goal)) < 2 * beyond.std + 0.5 * tol)
    assert np.all(inside.std < beyond.std) and np.all(beyond.std < far.std)
    assert inside.within(PLACE) and not far.within(PLACE)


def test_a_row_of_nests_is_taught_with_fewer_trials_than_goal_by_goal():
    with one_blas_thread():  # as `cell run` fits it
        _teach_a_row()


def _teach_a_row():
    goals = row_of_goals(10)
    counts = {}
    for predict in (True, False):
        teacher, plant = Teacher(TeachOptions(predict=predict)), FieldPlant()
        firsts = []
        for g in goals:
            before = plant.throws
            teaching = teacher.teach(hand_model(), g, plant, fake_plan)
            if teaching.run is not None:
                firsts.append(teaching.run.trials[0].error_measured.within(PLACE))
            else:  # no trial: the production throw would be its first; plan it as production does
                obs = plant(teaching.plan, 1)
                teacher.add(teaching.start, obs.measured, obs.measured_std)
                firsts.append(np.all(np.abs(obs.measured - g) <= tolerance_vector(PLACE)))
            assert plant.throws - before == teaching.trials + (teaching.run is None)
        counts[predict] = (plant.throws, firsts)
    paper_throws, carried_throws = counts[False][0], counts[True][0]
    assert paper_throws == 3 * len(goals)  # the paper: a miss, a hit, its confirmation, every goal
    assert carried_throws <= 0.6 * paper_throws
    assert all(counts[True][1][3:])  # after three goals the first throw lands within the placing tolerance


def test_a_prediction_out_of_reach_falls_back_to_the_goal():
    goals = row_of_goals(4)
    teacher = Teacher()
    for g in goals[:3]:
        teacher.teach(hand_model(), g, FieldPlant(), fake_plan)

    def planner(model, z):  # only the goals themselves can be planned
        return fake_plan(model, z, feasible=bool(np.any(np.all(np.isclose(goals, z), axis=1))))

    teaching = teacher.teach(hand_model(), goals[3], FieldPlant(), planner)
    assert teaching.run is not None and teaching.run.trials[0].plan.feasible
    assert np.allclose(teaching.run.trials[0].virtual_goal, goals[3])
    assert "out of reach" in teaching.run.trials[0].note
    assert INPUT_SCALE.shape == (4,)
