"""The paper's experiments (Figs. 10–12) as command schedules for the SIL/HIL runner.

* **Square wave per joint** (Fig. 10): from the home pose HOME_Q, joint j alone gets
  step set-points (``target_joint``) q0_j + A, q0_j − A, q0_j, each held ``half_period``
  s, joints one after another, the others holding.  Steps are 2A (default 0.3 rad): below
  the supervisor's following-error limit (``err_max`` = 0.5 rad in the default tables),
  so a step never trips FOLLOWING_ERROR by itself.
* **Circle in Cartesian space** (Figs. 11, 12): ``traj_circle`` in the XY plane at the
  tool orientation of HOME_Q, centre chosen so that the circle's start point (phase 0:
  centre + r·x̂) *is* FK(HOME_Q).  The firmware plans the (here near-zero) approach move,
  dry-runs the whole IK stream and then streams IK of the path's trapezoidal arc-length
  profile (ramp min(period/4, 0.5) s, docs/trajectory.md).  HOME_Q = (0, −0.4, 0, −0.9,
  0, 0) rad puts the tool 326 mm out and 507 mm up, elbow and wrist well bent: a 40 mm
  circle moves joints 1, 4, 5, 6 by < 0.5 rad and stays far from limits and from branch
  flips (checked by ``beearm.arm.trajectory.path_to_joints``; the pattern-6 start of Table 3
  drives joint 3 into its limit).  The plant starts at rest at HOME_Q.
* **Robustness**: the circle with payload × 0.5 / 1.5 and friction × 0.5 / 1.5.

Every run: ``arm`` at tick ARM_TICK (the plant is live from tick 0; the arm starts at
rest, unpowered, at HOME_Q), holding until MOTION_TICK, then the motion command; metrics
are taken from MOTION_TICK on (beearm.rig.metrics).  Times: ticks of Ts = 1 ms.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from beearm.arm import kinematics
from beearm.rig import hil
from beearm.rig.hil import Command, RunSpec

HOME_Q = (0.0, -0.4, 0.0, -0.9, 0.0, 0.0)  # rad
ARM_TICK = 2  # arm at once: an unpowered arm sags under gravity
MOTION_TICK = 400  # 0.4 s of holding first, so every controller starts the motion settled
ROBUSTNESS = (("payload", 0.5), ("payload", 1.5), ("friction", 0.5), ("friction", 1.5))


def rpy_of(R) -> tuple[float, float, float]:
    """(roll, pitch, yaw) with R = Rz(yaw)·Ry(pitch)·Rx(roll) (docs/protocol.md "Units")."""
    R = np.asarray(R, float)
    return (math.atan2(R[2, 1], R[2, 2]), -math.asin(max(-1.0, min(1.0, R[2, 0]))), math.atan2(R[1, 0], R[0, 0]))


def circle_geometry(radius_mm: float, q0=HOME_Q) -> dict:
    T = kinematics.fk(np.asarray(q0, float))
    start = T[:3, 3]
    return {"centre_mm": tuple(float(x) for x in start - np.array([radius_mm, 0.0, 0.0])),
            "radius_mm": float(radius_mm), "rpy_rad": rpy_of(T[:3, :3]), "plane": "XY",
            "start_mm": tuple(float(x) for x in start)}


def circle_spec(kind: str, *, radius_mm: float = 40.0, period_s: float = 4.0, turns: int = 1,
                settle_s: float = 0.5, payload_scale: float = 1.0, friction_scale: float = 1.0,
                q0=HOME_Q, table_image: bytes | None = None, name: str | None = None) -> RunSpec:
    """The circle experiment (Figs. 11–12) for controller ``kind``: arm at q0 (rad), hold,
    then ``turns`` circles of ``radius_mm`` (mm) taking ``period_s`` (s) each in the tool's
    plane, through the firmware's own IK stream, and ``settle_s`` (s) of holding after;
    ``payload_scale``/``friction_scale`` change the plant (robustness runs); ``table_image``
    is downloaded first (None: the firmware's compiled-in table of ``kind``)."""
    g = circle_geometry(radius_mm, q0)
    ramp = min(period_s / 4, 0.5)  # the firmware's tangential ramp (runtime.c cmd_traj_circle)
    duration = period_s * turns + ramp
    ticks = MOTION_TICK + int(round((duration + 0.3 + settle_s) * 1000))  # + approach margin
    cmds = [Command(ARM_TICK, "arm"),
            Command(MOTION_TICK, "traj_circle", (g["centre_mm"], radius_mm, period_s),
                    {"turns": turns, "plane": "XY", "rpy_rad": g["rpy_rad"]})]
    suffix = "" if (payload_scale, friction_scale) == (1.0, 1.0) else f"-payload{payload_scale:g}-friction{friction_scale:g}"
    return RunSpec(name or f"circle-{kind}{suffix}", kind, tuple(q0), ticks, cmds,
                   payload_scale=payload_scale, friction_scale=friction_scale, table_image=table_image,
                   meta={"experiment": "circle", "circle": {**g, "period_s": period_s, "turns": turns},
                         "motion_tick": MOTION_TICK})


def square_spec(kind: str, *, amplitude: float = 0.15, half_period_s: float = 0.75,
                joints=range(6), q0=HOME_Q, table_image: bytes | None = None) -> RunSpec:
    """The square wave per joint (Fig. 10): for each of ``joints`` in turn, steps of
    +``amplitude``, −``amplitude`` (rad) about q0 and back, each held ``half_period_s`` (s)."""
    hp = int(round(half_period_s * 1000))
    q0 = np.asarray(q0, float)
    cmds = [Command(ARM_TICK, "arm")]
    steps = []
    t = MOTION_TICK
    for j in joints:
        for level in (amplitude, -amplitude, 0.0):
            q = q0.copy()
            q[j] += level
            cmds.append(Command(t, "target_joint", (tuple(float(x) for x in q),)))
            steps.append({"joint": int(j), "tick": t, "target": float(q[j]), "size": None})
            t += hp
    prev = {}
    for s in steps:  # step size = new target − previous target of that joint
        s["size"] = s["target"] - prev.get(s["joint"], float(q0[s["joint"]]))
        prev[s["joint"]] = s["target"]
    return RunSpec(f"square-{kind}", kind, tuple(q0), t, cmds, table_image=table_image,
                   meta={"experiment": "square", "steps": steps, "amplitude": amplitude,
                         "half_period_s": half_period_s, "motion_tick": MOTION_TICK})


def run_all(specs, out_dir: Path, **run_kw) -> list[hil.RunResult]:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    results = []
    for s in specs:
        results.append(hil.run(s, out=out_dir / f"{s.name}.npz", workdir=out_dir / "work", **run_kw))
    return results


def circle_suite(kinds=hil.CONTROLLERS, **kw) -> list[RunSpec]:
    return [circle_spec(k, **kw) for k in kinds]


def robustness_suite(kinds=hil.CONTROLLERS, **kw) -> list[RunSpec]:
    out = []
    for k in kinds:
        for what, scale in ROBUSTNESS:
            out.append(circle_spec(k, payload_scale=scale if what == "payload" else 1.0,
                                   friction_scale=scale if what == "friction" else 1.0, **kw))
    return out


def square_suite(kinds=hil.CONTROLLERS, **kw) -> list[RunSpec]:
    return [square_spec(k, **kw) for k in kinds]
