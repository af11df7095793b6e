# Worked problem (a) of issue 25: the forging robot carries its gripper point E from its pose at
# u = [0 rad, 0.15 m, 0.12 m, 0 rad] to a point 0.6 m away in 2 s with minimum effort, its
# cylinder force limits (effort_bounds, BoxFDDP) and stroke limits (a barrier 5 mm inside)
# respected.  hybrid-pin optimize robots/forging/ocp/carry.yaml --out out/forging/carry
robot: ../forging.yaml
horizon: 2.0            # [s]
dt: 0.02                # [s]: 100 knots
integrator: rk4
frame: E
start: {u: [0.0, 0.15, 0.12, 0.0]}          # E at (0.397, 0, 1.266) m
goal: {position: [0.4615, 0.4752, 0.998]}   # [m], world (E at u = [0.8, 0.22, 0.2, 0.6])
weights: {effort: 1.0, velocity: 1.0e-2, goal: 1.0e4, terminal_velocity: 1.0e2, limits: 1.0e6}
limits: {margin: 0.005, forces: true}
solver: {max_iterations: 200, stop: 1.0e-7}   # crocoddyl's stopping test (cost ~0.1)
