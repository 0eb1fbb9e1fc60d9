"""``handsfree bench sim``: what the physics scene costs, and how well the scripted operator
does the task.

One run, in this process:

1. **parts**: one ``mj_step`` of the scene (robot, gripper, table, bin, four objects), one
   wake of the physics worker (every 10 ms: 5 steps, the fault checks, the snapshot), one
   control tick (PlaCo IK + limiter) driving the physics bridge, one scene-camera render
   (MuJoCo offscreen, 320×240, collision shapes, no shadows);
2. **the whole app** (page, API, ``--viewers`` websocket viewers, pipeline, control loop)
   on the demo's four-point operator (the same for both), frame arrival → robot command
   median / p95, with ``--bridge mujoco`` and with ``--bridge sim`` one after the other;
   for the physics also its real-time factor (simulated seconds per wall second);
3. **the scripted operator**: ``--episodes`` seeded episodes of "put the red cube in the
   bin" through the real pipeline (headless), success and simulated time per episode.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from app.bench.stats import load_line, markdown_table, quiet_verdict, summarize_ms


def time_parts(steps: int = 2000, ticks: int = 300, renders: int = 30) -> dict:
    """Timings of a physics step, a physics wake (5 steps, the fault checks, the state
    snapshot), a control tick and a scene render."""
    import mujoco

    from app.physics.bridge import MujocoBridge
    from app.physics.scene import build_scene
    from app.physics.scene_camera import SceneCamera
    from app.physics.world import PhysicsWorld
    from app.robot import RobotConfig, RobotController, RobotModel, Workspace
    from app.robot.description import cached_mjcf

    robot = RobotConfig.named("sawyer")
    model = RobotModel(robot)
    ws = Workspace(robot.workspace)
    scene = build_scene(cached_mjcf(), ws)
    world = PhysicsWorld(scene, model.home_q)
    step_s, wake_s = [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        mujoco.mj_step(world.model, world.data)
        step_s.append(time.perf_counter() - t0)
    for _ in range(steps // 10):
        t0 = time.perf_counter()
        world.step(5)
        wake_s.append(time.perf_counter() - t0)
    bridge = MujocoBridge(PhysicsWorld(scene, model.home_q))
    clock = [0.0]
    controller = RobotController(model, ws, bridge, clock=lambda: clock[0])
    tick_s = []
    for i in range(ticks):
        target = ws.to_robot(np.array([0.15 + 0.15 * np.sin(i / 40), 0.35, 0.12]))
        controller.set_target(target, now_s=clock[0])
        t0 = time.perf_counter()
        controller.tick(clock[0])
        tick_s.append(time.perf_counter() - t0)
        bridge.advance(5)
        clock[0] += 0.01
    camera = SceneCamera(scene, lambda: world.state)
    render_s: list[float] = []
    try:
        if camera.render_now(world.state) is not None:
            for _ in range(renders):
                t0 = time.perf_counter()
                camera.render_now(world.state)
                render_s.append(time.perf_counter() - t0)
    finally:
        camera.close()
    return {"step": summarize_ms(step_s), "wake": summarize_ms(wake_s),
            "tick": summarize_ms(tick_s),
            "render": summarize_ms(render_s), "camera_note": camera.note}


def run_episodes(seeds: list[int], timeout_sim_s: float = 60.0) -> list[dict]:
    """The scripted operator on each seed: success and simulated time to it [s]."""
    from app.config import AppConfig, SourceConfig
    from app.teleop.session import TeleopSession

    session = TeleopSession(AppConfig(bridge="mujoco", source=SourceConfig(spec="demo")))
    physics = session.physics
    assert physics is not None
    session.robot.set_enabled(True)      # the bench is the operator: deadman held
    session.start()
    out = []
    try:
        for seed in seeds:
            before = physics.state().episode
            session.new_episode(seed)
            while physics.state().episode == before:   # the reset runs on the physics thread
                time.sleep(0.01)
            state = physics.state()
            while not (state.success or state.fault or state.time_s > timeout_sim_s):
                time.sleep(0.02)
                state = physics.state()
            out.append({"seed": seed, "success": bool(state.success),
                        "time_s": state.time_s, "fault": state.fault})
    finally:
        session.stop()
    return out


def cli(argv: list[str]) -> int:
    """``handsfree bench sim [--duration S] [--viewers N] [--episodes N]``."""
    p = argparse.ArgumentParser(prog="handsfree bench sim", description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=20.0, help="seconds per app run (20)")
    p.add_argument("--viewers", type=int, default=1, help="connected viewers (1)")
    p.add_argument("--episodes", type=int, default=10, help="scripted episodes (10)")
    p.add_argument("--warmup", type=float, default=3.0, help="seconds before measuring (3)")
    args = p.parse_args(argv)
    from app.bench.e2e import run_one

    load_before = os.getloadavg()
    parts = time_parts()
    rows = [run_one(f"demo operator, --bridge {b}", args.duration, 30.0, args.viewers,
                    args.warmup, None, bridge=b) for b in ("mujoco", "sim")]
    episodes = run_episodes(list(range(args.episodes))) if args.episodes else []
    load_after = os.getloadavg()

    def ms(s: dict) -> str:
        return "n/a" if s["n"] == 0 else f"{s['median_ms']:.3f} / {s['p95_ms']:.3f}"

    print(markdown_table(["part", "median / p95 [ms]"], [
        ["physics step (mj_step, 2 ms of simulated time)", ms(parts["step"])],
        ["physics worker wake (5 steps + checks + state snapshot)", ms(parts["wake"])],
        ["control tick (IK + limiter) on the physics bridge", ms(parts["tick"])],
        ["scene camera render, 320×240" + (f" ({parts['camera_note']})"
                                           if parts["camera_note"] else ""), ms(parts["render"])],
    ]))
    print()
    print(markdown_table(
        ["app run", "arrival→robot command median / p95 [ms]", "real-time factor"],
        [[r["label"], ms(r["command"]), "—" if np.isnan(r["rtf"]) else f"{r['rtf']:.2f}"]
         for r in rows]))
    if episodes:
        won = [e for e in episodes if e["success"]]
        times = [e["time_s"] for e in won]
        print()
        print(markdown_table(["seed", "success", "simulated time [s]", "fault"],
                             [[e["seed"], "yes" if e["success"] else "no", f"{e['time_s']:.1f}",
                               e["fault"] or ""] for e in episodes]))
        median = f"{np.median(times):.1f} s" if times else "n/a"
        print(f"\nScripted operator: {len(won)} of {len(episodes)} episodes succeeded; median "
              f"simulated time per pick-and-place {median}.")
    print(f"\n{load_line('before', load_before)}\n{load_line('after', load_after)}")
    print(f"Run: {quiet_verdict(load_before[0], load_after[0])}.")
    return 0
