"""telesync: the paper's master/slave synchronization controller with on-line obstacle
avoidance, its robot models and its experiment, from Python.

SI units throughout (m, rad, kg, N·m, s); arrays are float64 numpy arrays.

    import telesync
    robot = telesync.Robot.builtin("slave_planar3")
    controller = telesync.Controller(robot, telesync.ControllerParams.paper(robot.dof))
    result = controller.step(0.0, q, v, target=[0.245, -0.2875], obstacles=[(0.03, -0.28)],
                             obstacle_radius=0.02)
    tau = result.tau   # N·m, finite and within the effort limits
"""

from ._telesync import (
    Controller,
    ControllerParams,
    PaperMaster,
    Plant,
    Robot,
    Scenario,
    StepError,
    StepResult,
    __version__,
    default_scenario,
    run,
)

__all__ = [
    "Controller",
    "ControllerParams",
    "PaperMaster",
    "Plant",
    "Robot",
    "Scenario",
    "StepError",
    "StepResult",
    "__version__",
    "default_scenario",
    "run",
]
