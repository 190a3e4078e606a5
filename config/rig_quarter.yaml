# A quarter-car lab rig (issue 9): the manufacturer's nominal values of a Quanser-style active
# suspension rig -- a body plate on a suspension spring and damper above a tire plate, the tire
# plate on a tire spring and damper above the rig's moving base (the "road"), the actuator
# between body and tire plate. SI units.
# Read with `ride7dof simulate|emulate|gap --vehicle config/rig_quarter.yaml`
# (VehicleParams.from_yaml): a quarter layout takes only mass, mu, ks, cs, kt, ct (and gravity);
# names it leaves out start from the nominal car's quarter share (shared/INTERFACE.md "Layouts").
vehicle:
  layout: quarter
  mass: 2.45          # body plate, sprung mass (kg)
  mu: 1.0             # tire plate, unsprung mass (kg)
  ks: 900.0           # suspension spring (N/m)
  cs: 7.5             # suspension damper (N s/m)
  kt: 1250.0          # tire spring (N/m)
  ct: 5.0             # tire damper (N s/m)
  gravity: 9.81       # (m/s^2)
