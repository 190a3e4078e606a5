# The nominal vehicle of shared/INTERFACE.md: Table 1 of Abu Bakar, Mohd Samin & Abd Aziz
# (2014), with l_f from an assumed 60/40 front/rear split of the sprung weight.
# Read by `ride7dof simulate --vehicle config/vehicle_nominal.yaml` (VehicleParams.from_yaml);
# parameters left out keep these values. SI units.
# `layout` picks full (7 DOF), half_pitch, half_roll or quarter; a reduced layout's file starts
# from the nominal car's share (half: 625 kg body, quarter: 312.5 kg) and takes only the names
# its layout uses (shared/INTERFACE.md "Layouts"), e.g. for a quarter-car rig:
#   vehicle: {layout: quarter, mass: 2.45, mu: 1.0, ks: 900, cs: 7.5, kt: 1250, ct: 5}
vehicle:
  layout: full
  mass: 1250.0        # sprung mass M_b (kg)
  ixx: 289.0          # roll inertia about the CG (kg m^2)
  iyy: 3300.0         # pitch inertia about the CG (kg m^2)
  l_f: 1.04           # CG to front axle (m), assumption: 60 % of the weight on the front axle
  track: 1.5          # track width t (m)
  wheelbase: 2.6      # wheelbase L (m)
  mu_front: 50.0      # unsprung mass per front corner (kg)
  mu_rear: 50.0       # unsprung mass per rear corner (kg)
  ks_front: 17900.0   # suspension spring per corner (N/m)
  ks_rear: 17900.0
  cs_front: 3100.0    # suspension damper per corner (N s/m)
  cs_rear: 3100.0
  kt_front: 23000.0   # tire stiffness per corner (N/m), low for a tire; kept as published
  kt_rear: 23000.0
  ct_front: 0.0       # tire damping per corner (N s/m); the seed's model has none
  ct_rear: 0.0
  gravity: 9.81       # (m/s^2)
