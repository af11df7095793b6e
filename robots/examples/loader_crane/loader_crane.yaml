# A 5 t·m knuckle-boom loader crane (truck-mounted: slewing column, main boom, outer boom,
# one telescope), designed for the hybrid_pin README's designer walk-through. Sizes are of the
# class of 5-6 t·m cranes in public catalogues (column ~2 m, outreach 6-6.5 m, 250 bar, lift
# cylinder bore ~110 mm), rounded; masses are estimates (steel, rho = 7850 kg/m^3), every
# inertia follows from the shape beside it; the cylinders' barrels and rods get theirs from
# their diameters and lengths (`cylinders:`, README.md in this folder, 'Numbers').
# Units: m, rad, kg, N, Pa. The booms act in the x-z plane of the column: a revolute joint
# with axis [0, -1, 0] turns its x axis toward z by the joint value (q_main > 0 raises the main
# boom; q_outer < 0 folds the outer boom down under it).
name: loader_crane
gravity: [0.0, 0.0, -9.81]
actuated: [q_slew, lift_stroke, fold_stroke, q_tele]   # u: slew, two cylinder strokes, telescope
end_effector: {name: hook, link: extension, xyz: [1.0, 0.0, 0.0]}  # hook pin at the tip

main_links:
  - name: column                      # slewing column on the truck's subframe
    # slewing bearing 1.0 m above the ground (truck frame height, assumed); +-3.14 rad (one
    # turn, i.e. +-180 deg: the limits are radians); 12 kN m slewing torque (rack-and-pinion
    # slew of this class, assumed)
    joint: {name: q_slew, type: revolute, origin: {xyz: [0, 0, 1.0]}, axis: [0, 0, 1],
            limits: {lower: -3.14, upper: 3.14, effort: 12000.0, velocity: 0.4}}
    # 250 kg: 2.0 m welded box 300 x 300 mm plus the slewing housing (estimate)
    inertial: {mass: 250.0, com: [0, 0, 1.0], shape: {type: box, size: [0.3, 0.3, 2.0]}}
  - name: main_boom                   # 2.5 m main (inner) boom, pivot -> knuckle
    # main boom pivot on top of the 2.0 m column, 0.15 m ahead of the slewing axis
    joint: {name: q_main, type: revolute, origin: {xyz: [0.15, 0, 2.0]}, axis: [0, -1, 0]}
    # 130 kg: box section 200 x 250 mm, 6 mm walls, plus bosses (estimate)
    inertial: {mass: 130.0, com: [1.25, 0, 0], shape: {type: box, size: [2.5, 0.2, 0.25]}}
  - name: outer_boom                  # 2.2 m outer boom, knuckle -> boom tip
    joint: {name: q_outer, type: revolute, origin: {xyz: [2.5, 0, 0]}, axis: [0, -1, 0]}
    # 95 kg: box section 180 x 220 mm (estimate)
    inertial: {mass: 95.0, com: [1.1, 0, 0], shape: {type: box, size: [2.2, 0.18, 0.22]}}
  - name: extension                   # one telescope, 1.5 m of extension inside the outer boom
    # its frame 1.2 m out along the outer boom: the hook (1.0 m further) sits at the outer
    # boom's tip, 2.2 m, when retracted; 20 kN telescope cylinder (assumed)
    joint: {name: q_tele, type: prismatic, origin: {xyz: [1.2, 0, 0]}, axis: [1, 0, 0],
            limits: {lower: 0.0, upper: 1.5, effort: 20000.0, velocity: 0.3}}
    # 55 kg: box 140 x 180 mm, 1.8 m long, 0.8 m of it inside the outer boom at q_tele = 0
    inertial: {mass: 55.0, com: [0.1, 0, 0], shape: {type: box, size: [1.8, 0.14, 0.18]}}

# The two cylinders as parts: each expands into a type-A loop (barrel pivot `<name>_pivot`,
# rod stroke `<name>_stroke`, cut pin `<name>_pin`); push = relief x pi bore^2/4, pull = relief x
# pi (bore^2 - rod^2)/4; barrel (steel tube, wall bore/10, closed length long) and rod (steel
# bar, (closed + stroke)/2 long) masses from the geometry.
cylinders:
  - name: lift                        # main boom cylinder, bore 110 / rod 70 mm, 250 bar
    base: column
    link: main_boom
    base_pin: [0.25, 0, 0.2]          # low on the column's front, 0.2 m above the bearing
    link_pin: [0.9, 0, -0.25]         # lug under the main boom, 0.9 m out from its pivot
    closed_length: 1.50               # [m] retracted pin-to-pin: main boom at -15 deg
    stroke: 1.10                      # [m] extended: main boom at +70 deg (`check`)
    bore: 0.110
    rod: 0.070
    relief_pressure: 25.0e+6          # [Pa] = 250 bar: push 237.6 kN, pull 141.4 kN
    velocity: 0.15                    # [m/s]: 86 L/min into the bore side at full speed
    assembly_mode: -1                 # the branch with the boom above the cylinder
  - name: fold                        # outer boom cylinder, under-slung, bore 100 / rod 60 mm
    base: main_boom
    link: outer_boom
    base_pin: [1.0, 0, -0.3]          # under the main boom, 1.0 m out from its pivot
    link_pin: [0.35, 0, -0.15]        # lug under the outer boom, 0.35 m past the knuckle
    closed_length: 1.18               # [m] retracted: outer boom folded to -125 deg
    stroke: 0.65                      # [m] extended: outer boom at -7.6 deg (nearly straight)
    bore: 0.100
    rod: 0.060
    relief_pressure: 25.0e+6          # [Pa] = 250 bar: push 196.3 kN, pull 125.7 kN
    velocity: 0.15
    assembly_mode: -1                 # the branch with the outer boom unfolding upward
