"""08 — Model-predictive control: braking in time for a joint limit, against the one-step QP.

The Panda's tool is sent along a line 0.5 m forward and 0.2 m up in 1 s (quintic timing, 100 Hz), out
of reach: the elbow (joint 4) straightens toward its upper limit at speed. Both controllers track the
tool position (orientation free) within the model's position and speed limits and an acceleration limit
of 10 rad/s^2 on every joint:

- the one-step QP (``dk.control.QP``) sees the limit one step ahead only: when it must brake harder than
  10 rad/s^2 to keep the position limit, its step is infeasible and it keeps the position limit by
  breaking the acceleration limit;
- the MPC (``dk.control.MPC``, horizon 20 steps of 10 ms, previewing the trajectory) plans every step
  of the next 0.2 s within every limit and never breaks any.

Prints per controller the RMS and final tracking error (mm), the largest joint acceleration (rad/s^2),
the steps reported infeasible, the largest elbow angle reached (its limit is -0.0698 rad), and the time
per step. ``python examples/08_mpc.py --plot mpc.png`` also draws the elbow angle and the largest joint
acceleration of both over time (matplotlib).
"""

import sys

import numpy as np

import diffik as dk

DT, AMAX = 0.01, 10.0
robot = dk.robots.panda()
q0 = np.array([0.0, 0.0, 0.0, -1.2, 0.0, 1.2, 0.78])
start = robot.fk(q0)
end = start.copy()
end[:3, 3] += [0.5, 0.0, 0.2]
line = dk.Trajectory.line(start, end, duration=1.0)

limits = [dk.control.PositionLimit(), dk.control.VelocityLimit(), dk.control.AccelerationLimit([AMAX] * 7)]
position_only = dict(position_cost=1.0, orientation_cost=0.0)
qp = dk.control.QP(robot, tasks=[dk.control.FrameTask(**position_only), dk.control.PostureTask()], limits=limits)
mpc = dk.control.MPC(
    robot,
    tasks=[dk.control.FrameTask(**position_only), dk.control.PostureTask(cost=1e-6)],
    limits=limits,
    horizon=20,
    dt=DT,
)
mpc.set_reference(line)

print(
    f"{'controller':<10} {'rms mm':>8} {'final mm':>9} {'max acc':>8} {'infeasible':>10} {'max q4':>8} {'us/step':>8}"
)
logs = {}
for name, controller in [("QP", qp), ("MPC", mpc)]:
    log = logs[name] = dk.control.track(robot, line, controller, DT, q0)
    s = log.summary()
    rates = np.vstack([np.zeros(7), log.q_dot])
    acceleration = np.abs(np.diff(rates, axis=0)).max() / DT
    print(
        f"{name:<10} {1e3 * s['rms_position_error']:8.1f} {1e3 * log.position_error[-1]:9.1f} "
        f"{acceleration:8.2f} {s['failed_steps']:10d} {log.q[:, 3].max():8.4f} {1e6 * s['seconds_per_step']:8.0f}"
    )
plan = mpc.plan
print(
    f"MPC plan at the end: {plan.u.shape[0]} steps, predicted tip moves {1e3 * np.linalg.norm(plan.tip[-1] - plan.tip[0]):.1f} mm"
)

if "--plot" in sys.argv[1:]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = sys.argv[sys.argv.index("--plot") + 1]
    fig, (ax_q, ax_a) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for (name, log), colour in zip(logs.items(), ["tab:orange", "tab:blue"], strict=True):
        rates = np.vstack([np.zeros(7), log.q_dot])
        acc = np.abs(np.diff(rates, axis=0)).max(axis=1) / DT
        ax_q.plot(log.t, log.q[:, 3], color=colour, label=name)
        ax_a.plot(log.t, acc, color=colour, label=name)
    ax_q.axhline(robot.upper[3], color="k", ls="--", lw=0.8, label="elbow limit")
    ax_q.set_ylabel("elbow q4 (rad)")
    ax_q.set_title("A line out of reach drives the elbow to its limit")
    ax_q.legend()
    ax_a.axhline(AMAX, color="k", ls="--", lw=0.8, label="acceleration limit")
    ax_a.set_ylabel("largest |joint acceleration| (rad/s^2)")
    ax_a.set_xlabel("t (s)")
    ax_a.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")
