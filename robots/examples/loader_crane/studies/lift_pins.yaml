# Where to pin the lift cylinder of the loader crane (robots/examples/loader_crane): the
# barrel's base pin on the column (x ahead of the slewing axis, z above the bearing, column
# frame [m]). The closed length follows the pin (`expr:`) so that the retracted cylinder still
# holds the main boom at its lowest angle, -15.1 deg: the rod's lug is then at (0.9538, 1.5242)
# in the column frame, and closed = its distance from the base pin; the 1.10 m stroke is kept.
# Each candidate: the workspace with the slew at 0 and the telescope out (lift and fold strokes
# swept, 5 x 5), the holding forces with 1 t at the hook there, and a small load chart at 5 m
# outreach (main boom raised: where the lift cylinder works hardest).
name: lift_pins
base: ../loader_crane.yaml
parameters:
  - {name: pin_x, path: "cylinders[lift].base_pin[0]", values: [0.15, 0.20, 0.25, 0.30, 0.35]}
  - {name: pin_z, path: "cylinders[lift].base_pin[2]", values: [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]}
  - {name: closed, path: "cylinders[lift].closed_length",
     expr: "sqrt((0.9538 - pin_x)**2 + (1.5242 - pin_z)**2)"}
sampling: {method: grid}
evaluation:
  workspace: {grid: 5, fix: {q_slew: 0.0, q_tele: 1.5}}
  payload: 1000.0
  load_chart: {radius: [5.0], height: [4.0, 5.0, 6.0], fix: {q_tele: 1.5}}
metrics: [min_sigma_jz, "min_transmission_deg:lift", "peak_pressure:lift",
          "peak_pressure:fold", "peak_effort_ratio:lift_stroke"]
constraints: {strokes_closable: true, min_transmission_deg: {lift: 15.0},
              max_pressure_bar: {lift: 250.0}}
chunk_size: 4
