"""Simulate a 30 s maneuver at 1 kHz (free-floating, RW mode with ideal and with the URDF's wheels), median of 5 runs.

The maneuver is the 30 s joint interpolation of ptp-3phase's end configurations
(quintic profile); the span timed is simulate() alone: sampling, batch momentum
maps, SO(3) integration and energies. With the URDF's wheels (0.2 N m) the wheels
saturate on this maneuver, so that run includes the step-by-step saturated control.

    python benchmarks/simulate.py
"""

import statistics
import time

import numpy as np

import planner
from planner.model.simulate import simulate
from planner.model.trajectory import Trajectory


def quintic(q0, q1, duration):
    def sampler(ts):
        s = ts[:, None] / duration
        pos = 10 * s**3 - 15 * s**4 + 6 * s**5
        vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
        return q0 + (q1 - q0) * pos, (q1 - q0) * vel

    return Trajectory(0.0, duration, sampler)


def main():
    robot = planner.load_robot("ets7-7dof")
    traj = quintic(np.deg2rad([-20, -40, 0, -60, 180, 180, 0]), np.deg2rad([-120, 50, 0, -60, 180, 180, 0]), 30.0)
    simulate(robot, traj)  # compile / load the batch maps outside the timing
    modes = {
        "free-floating": (False, None),
        "RW, ideal wheels": (True, (np.inf, np.inf)),
        "RW, URDF wheels": (True, None),
    }
    for name, (wheels, limits) in modes.items():
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            sim = simulate(robot, traj, dt=1e-3, wheels=wheels, wheel_limits=limits)
            times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        print(
            f"{name}: {len(sim.t) - 1} steps in {med:.3f} s (median of 5), saturated "
            f"{sim.saturated.mean():.0%} of steps; target <= 1 s: {'met' if med <= 1 else 'NOT met'}"
        )


if __name__ == "__main__":
    main()
