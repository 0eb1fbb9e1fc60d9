"""``handsfree bench ik``: PlaCo IK speed on targets in the robot workspace W.

What is timed (``time.perf_counter``, one process, single thread):

- **QP step**: one :meth:`IKSolver.step`: aim the clamped position task, one PlaCo
  ``KinematicsSolver.solve`` (QP with position, axis, posture and damping tasks, joint and
  velocity limits), forward kinematics update, error. Timed from home toward each target.
- **cold solve**: :meth:`IKSolver.solve` from the home pose to a random target on W, until
  within 0.1 mm (or 100 steps), with its iteration count.
- **tracking solve**: the control loop's case: warm-started from the previous solution,
  the target moved 2.5 mm (a hand at 0.25 m/s sampled at 100 Hz).
- **control tick**: one :meth:`RobotController.tick` (safety → IK → limiter → sim bridge
  → snapshot) while following a moving target.
- **reference**: one PlaCo forward-kinematics update of the same robot, so the IK figures
  can be read as a multiple of plain FK on the same machine.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from app.bench.stats import markdown_table, summarize_ms


def _us(samples_s: list[float]) -> tuple[float, float, int]:
    s = summarize_ms(samples_s)
    return s["median_ms"] * 1e3, s["p95_ms"] * 1e3, int(s["n"])


def cli(argv: list[str]) -> int:
    """Run the benchmark and print a Markdown table (times in [µs])."""
    parser = argparse.ArgumentParser(prog="handsfree bench ik", description=__doc__.split("\n")[0])
    parser.add_argument("--robot", default="sawyer",
                        help="a robot in robots/, a robot.yaml or its folder (default sawyer)")
    parser.add_argument("--urdf", default=None, help="use this URDF instead of the robot's")
    parser.add_argument("-n", "--targets", type=int, default=500, help="random targets on W")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    args = parser.parse_args(argv)

    from app.robot import RobotConfig, RobotController, RobotModel, Workspace
    from app.robot.ik import IKSolver

    config = RobotConfig.load(args.robot, urdf=args.urdf)
    model = RobotModel(config)
    workspace = Workspace(config.workspace)
    ik = IKSolver(model, tool_axis_target=-workspace.normal_R)
    rng = np.random.default_rng(args.seed)
    w, h = workspace.size_m
    targets = workspace.to_robot(np.c_[rng.uniform(0, w, args.targets),
                                       rng.uniform(0, h, args.targets)])
    clock = time.perf_counter

    ref, step = [], []
    for target in targets[: min(200, len(targets))]:
        ik.fk(model.home_q)
        for _ in range(5):
            t0 = clock()
            ik.step(target)
            step.append(clock() - t0)
        t0 = clock()
        ik.fk(model.home_q)
        ref.append(clock() - t0)

    cold, cold_iters, errors = [], [], []
    for target in targets:
        t0 = clock()
        result = ik.solve(target, model.home_q)
        cold.append(clock() - t0)
        cold_iters.append(result.iterations)
        errors.append(result.error_m)

    track, track_iters = [], []
    q = ik.solve(targets[0], model.home_q).q
    direction = np.array([0.0, -1.0, 0.3]) / np.linalg.norm([0.0, -1.0, 0.3])
    p = targets[0].copy()
    for _ in range(len(targets)):
        p_next, _ = workspace.clip(p + 0.0025 * direction)
        if np.allclose(p_next, p):
            direction = -direction
            continue
        p = p_next
        t0 = clock()
        result = ik.solve(p, q)
        track.append(clock() - t0)
        track_iters.append(result.iterations)
        q = result.q

    controller = RobotController(model, workspace)
    ticks = []
    t_sim = 0.0
    for k in range(len(targets)):
        s = k / 100.0
        target = workspace.to_robot(np.array([w * (0.5 + 0.3 * np.sin(s)),
                                              h * (0.5 + 0.3 * np.cos(s)), 0.0]))
        controller.set_target(target, t_sim)
        t0 = clock()
        controller.tick(t_sim)
        ticks.append(clock() - t0)
        t_sim += 0.01

    errors_m = np.array(errors)
    rows = []
    for name, samples, iters in (
        ("QP step (one PlaCo iteration)", step, None),
        ("cold solve from home", cold, cold_iters),
        ("tracking solve (2.5 mm moves)", track, track_iters),
        ("control tick (safety, IK, limiter, sim)", ticks, None),
        ("reference: PlaCo FK update", ref, None),
    ):
        med, p95, n = _us(samples)
        it = "" if iters is None else f"{np.median(iters):.0f} / {np.percentile(iters, 95):.0f}"
        rows.append((name, n, med, p95, it))
    print(f"IK on {config.name} ({model.n_joints} joints), {len(targets)} random targets on W; "
          f"solved within 1 mm: {100 * np.mean(errors_m <= 1e-3):.1f} %, "
          f"median error {np.median(errors_m) * 1e6:.1f} µm")
    print(markdown_table(["what", "n", "median µs", "p95 µs", "iterations median / p95"], rows))
    return 0
