# The vehicle that reproduces the seed's Figs. 2-5 (docs/paper_figures.md): Table 1 of
# Abu Bakar, Mohd Samin & Abd Aziz (2014) as in vehicle_nominal.yaml, except the tire stiffness,
# 230 kN/m per corner instead of the published 23 kN/m (most likely a missing zero: a passenger
# car tire is 150-300 kN/m). With it the pitch test fills the paper's own axis ranges; with the
# published value it fills a tenth of them. The nominal (vehicle_nominal.yaml, INTERFACE.md)
# stays Table 1 as published. Read by VehicleParams.from_yaml, e.g.
#   ride7dof simulate paper_pitch_test --vehicle config/vehicle_paper_figures.yaml --out DIR
# SI units.
vehicle:
  mass: 1250.0        # sprung mass M_b (kg), Table 1
  ixx: 289.0          # roll inertia about the CG (kg m^2), Table 1
  iyy: 3300.0         # pitch inertia about the CG (kg m^2), Table 1
  l_f: 1.04           # CG to front axle (m), assumption (Table 1 gives only L): 60 % front
  track: 1.5          # track width t (m), Table 1
  wheelbase: 2.6      # wheelbase L (m), Table 1
  mu_front: 50.0      # unsprung mass per front corner (kg), Table 1
  mu_rear: 50.0       # unsprung mass per rear corner (kg), Table 1
  ks_front: 17900.0   # suspension spring per corner (N/m), Table 1
  ks_rear: 17900.0
  cs_front: 3100.0    # suspension damper per corner (N s/m), Table 1
  cs_rear: 3100.0
  kt_front: 230000.0  # tire stiffness per corner (N/m): ten times Table 1's 23000
  kt_rear: 230000.0
  gravity: 9.81       # (m/s^2)
