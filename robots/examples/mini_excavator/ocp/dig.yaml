# Worked problem (b) of issue 25: the mini excavator's digging pass. The bucket tip starts above
# the ground ahead of the machine (u = [0, 0.40 m, 0.10 m, -0.5 rad]: tip (2.94, 0, 0.92) m),
# goes down into the ground (waypoint at 0.9 s), drags toward the machine at depth (2.1 s), comes
# up out of the ground in front of the cab (goal at 3 s), with minimum effort, within the
# cylinders' push/pull limits (effort_bounds) and 5 mm inside the stroke limits.
#   hybrid-pin optimize robots/examples/mini_excavator/ocp/dig.yaml --out out/exc/dig
robot: ../mini_excavator.yaml
horizon: 3.0            # [s]
dt: 0.03                # [s]: 100 knots
integrator: rk4
frame: bucket_tip
start: {u: [0.0, 0.40, 0.10, -0.5]}
waypoints:
  - {time: 0.9, position: [2.6, 0.0, -0.30]}    # [s] (knot 30), [m] world: into the ground
  - {time: 2.1, position: [2.0, 0.0, -0.35]}    # (knot 70) the drag at depth
goal: {position: [1.9, 0.0, 0.5]}               # out of the ground
weights: {effort: 1.0, velocity: 1.0e-2, goal: 1.0e4, terminal_velocity: 1.0e2,
          waypoints: 1.0e4, limits: 1.0e6}
limits: {margin: 0.005, forces: true}
solver: {max_iterations: 200, stop: 1.0e-7}   # crocoddyl's stopping test (cost ~1e-2)
