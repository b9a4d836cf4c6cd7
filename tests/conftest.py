import numpy as np
import pytest

from cell.cli import main

from cell.model import ArmModel, RestingGeometry, ThrowModel, TorqueSpeedCurve

PAPER_GOAL = np.array([0.0, 0.4, np.radians(150.0), 0.0])


def hand_model(plate_thickness=0.004, viscous=0.05) -> ThrowModel:
    """The paper's cell typed by hand (independent of the YAML loader)."""
    m_arm, L, t = 2700 * 0.62 * 0.15 * 0.006, 0.62, 0.006
    arm = ArmModel(
        inertia=m_arm * (L**2 + t**2) / 12 + m_arm * (t / 2) ** 2,
        first_moment_u=0.0,
        first_moment_v=-m_arm * t / 2,
        theta_min=-np.pi / 2,
        theta_max=np.pi / 2,
        theta_dot_max=4 * np.pi,
        torque_curve=TorqueSpeedCurve((0.0, 4 * np.pi), (18.0, 0.7 * 18.0)),
        viscous_friction=viscous,
        radius_min=0.10,
        radius_max=0.30,
        plate_thickness=plate_thickness,
        stopper_height=0.002,
    )
    m = 0.029
    part = RestingGeometry(mass=m, inertia=m * (0.06**2 + 0.03**2) / 12, height=0.015, l_A=0.03, l_B=0.03)
    return ThrowModel(part, arm, gravity=9.81)


@pytest.fixture
def model() -> ThrowModel:
    return hand_model()


def run_cli(capsys, *argv):
    """Exit code, stdout and stderr of ``cell *argv``, whether main returns or exits."""
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="session")
def paper_cell():
    """The default layout's nominal model, plant and block: (model, plant spec, part body)."""
    from cell.task import load_layout, load_part, throw_model
    from cell.sim.settings import part_body, plant_spec

    layout, part = load_layout(), load_part()
    return throw_model(layout, part), plant_spec(layout), part_body(part)


@pytest.fixture(scope="session")
def paper_trial(paper_cell):
    """The paper's throw on the default plant, simulated once per test run: (the plan, its ground-truth record)."""
    from cell.run.sim_thrower import command_from_plan
    from cell.plan import plan
    from cell.sim.plant import Plant

    model, spec, body = paper_cell
    result = plan(model, PAPER_GOAL)
    assert result.feasible
    with Plant(spec, body) as plant:
        record = plant.throw(command_from_plan(result, model, result.release.flight_time + 0.005))
    return result, record
