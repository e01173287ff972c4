"""poise: model-predictive balance and walking control for legged robots.

The core is a linear-inverted-pendulum (LIPM) MPC with the centre of pressure as a
state of its own (formulation D). This package exposes the models, their
discretisation, the prediction matrices and condensed QP as numpy arrays, and the
numerical study of the paper's Table II.

Example::

    import poise
    Ad, Bd = poise.discretize(poise.Formulation.D)
    At, Bt = poise.prediction_matrices("D", "cop", 250)
    rows = poise.analyze(horizons=[1.5, 2.5])

    mpc = poise.Mpc("D", "cop")                    # the real-time controller, one axis
    tl = poise.walk_timeline()
    cmd = mpc.step(0.0, 0.0, 0.0, 0.0, tl["pref"][1:251], tl["pmin"][1:251], tl["pmax"][1:251])
    plan = poise.plan(duration=100.0)              # one QP over 100 s
    res = poise.run(push="imp:2.4:0.05:0.5")       # a closed-loop walk, numpy traces
    table = poise.bench_disturbance(formulations=["D"], objectives=["cop"])

    robot = poise.Robot.builtin("g1")             # rigid-body dynamics, Pinocchio conventions
    q = robot.neutral()
    M = robot.mass_matrix(q)
    J = robot.frame_jacobian(q, "left_ankle_roll_link")
    wbc = poise.WholeBodyController(robot)       # whole-body inverse-dynamics QP
    out = wbc.solve(q_standing, v, com_acc=np.array([0.1, 0.0, 0.0]))  # tau, qdd, forces

    plant = poise.MultibodyPlant("g1", terrain="flat")  # the multibody plant, dropped from 2 cm
    plant.step_posture(2000)                       # 1 s holding the PD standing posture
    forces = plant.contacts()["force"]             # per sole corner, world frame

    res = poise.walk("g1-walk", push="40N:3.0:0.1:x")  # G1 walks under MPC D + WBC
    res["survived"], res["com"], res["cop"], res["landings"]["error"]

    wc = poise.WalkingController("g1")             # the walking controller on any plant
    wc.walk(steps=10, step_length=0.2)
    cmd = wc.step(t, q, v, foot_wrenches)          # tau, q_des, v_des, kp, kd
    q, v = poise.from_mujoco(data.qpos, data.qvel) # MuJoCo's layout to Pinocchio's

    poise.sweep("examples/sweeps/horizon_vs_push.toml", "out.parquet")  # all cores
    poise.sweep(spec, "out.parquet", engine="ray", address="auto")      # a Ray cluster
"""

from ._poise import (
    INV_EPS,
    ConfigError,
    Formulation,
    ModelError,
    Mpc,
    MultibodyPlant,
    Output,
    Params,
    PoiseError,
    Robot,
    RobotDescription,
    UrdfError,
    WalkingController,
    WholeBodyController,
    __version__,
    analyze,
    bench_disturbance,
    continuous,
    discretize,
    from_mujoco,
    log_truncated,
    output_matrix,
    plan,
    prediction_matrices,
    qp_matrices,
    run,
    read_log,
    to_mujoco,
    walk,
    walk_timeline,
    write_synthetic_log,
)
from . import _records
from ._records import *  # noqa: F403  (the result record classes)
from .sweeps import sweep

__all__ = [
    "INV_EPS",
    "ConfigError",
    "Formulation",
    "ModelError",
    "Mpc",
    "MultibodyPlant",
    "Output",
    "Params",
    "PoiseError",
    "Robot",
    "RobotDescription",
    "UrdfError",
    "WalkingController",
    "WholeBodyController",
    "__version__",
    "analyze",
    "bench_disturbance",
    "continuous",
    "discretize",
    "from_mujoco",
    "log_truncated",
    "output_matrix",
    "plan",
    "prediction_matrices",
    "qp_matrices",
    "run",
    "read_log",
    "to_mujoco",
    "walk",
    "walk_timeline",
    "write_synthetic_log",
    "sweep",
    *_records.__all__,
]
