# A roll-plane half-car lab rig (issue 21): the builder's nominal values, from the datasheet
# `car_rig_data.xlsx` of the public repository DARKMOONlite/DS-C_B-Half-Car-Rig-Analysis, as
# shared/data/halfcar_rig/README.md gives them -- a body (the sprung mass, in heave and roll) on
# a suspension spring and damper at each side above a wheel (unsprung) mass, each wheel on a
# tyre spring above the rig's fixed base (the "road", zero in its drop tests). SI units.
# Read with `ride7dof simulate|emulate|gap --vehicle config/rig_halfcar.yaml`
# (VehicleParams.from_yaml): a half_roll layout takes mass, ixx, track, mu, ks, cs, kt, ct (and
# gravity), one value per side: its corners are l (left, y = +track/2) and r (right,
# y = -track/2), where the springs, dampers, tyres and the LVDTs sit.
#
# One file for both damper settings of the drop tests (damped_1000 and undamped): the datasheet
# gives 100 N s/m, and the diagnosis is to find the damping of each setting. A second file with
# cs = 0 for the undamped runs was not written because (1) the undamped runs still ring down
# (the centre drops' body peaks fall from 25-26 mm to 3-4 mm in four cycles, by 7 to 5 mm a
# cycle: mostly friction), so zero is not the right value either, (2) a search relative to a nominal of zero, or on a log scale, has nothing to scale,
# and (3) one reference for both settings lets the two fitted dampings be compared directly.
# These are a datasheet's values: they may be off, and the rig may have friction, play or stops
# the linear model lacks (finding that out is what `ride7dof gap` is for).
vehicle:
  layout: half_roll
  mass: 433.0         # body, sprung mass (kg)
  ixx: 82.7           # body roll moment of inertia about its CG (kg m^2)
  track: 1.5          # twice the half track: 0.75 m from the CG to each side (m)
  mu: 56.1            # wheel, unsprung mass, each side (kg)
  ks: 20500.0         # suspension spring, each side (N/m)
  cs: 100.0           # suspension damping, each side, the damped setting (N s/m)
  kt: 147200.0        # tyre spring, each side (N/m)
  ct: 0.0             # tyre damping (N s/m)
  gravity: 9.81       # (m/s^2)
