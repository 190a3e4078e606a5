# Parameters of the ride7dof_sim node for the quarter-car lab rig of config/rig_quarter.yaml
# (the same vehicle values): a body plate on a suspension spring and damper above a tire plate,
# the tire plate on a tire spring and damper above the rig's moving base, the actuator between
# body and tire plate. SI units.
# Use: ride7dof_sim --ros-args --params-file config/ride7dof_rig_quarter.yaml -p name:=value
# A quarter layout takes only the axle-free vehicle.* parameters below (shared/INTERFACE.md
# "Layouts"); its inputs road/wheel_heights and actuator/forces hold one value, it publishes
# accel/sprung/q, accel/unsprung/q and (sensors.displacement) the plate positions and the
# travel; every other parameter keeps its default (config/ride7dof_sim.yaml).
# Keyed /** (every node) so that the values apply whatever the namespace or the node name
# (ros2 launch ride7dof_ros sim.launch.py namespace:=car1 params_file:=...).
/**:
  ros__parameters:
    vehicle.layout: 'quarter'
    vehicle.mass: 2.45          # body plate, sprung mass (kg)
    vehicle.mu: 1.0             # tire plate, unsprung mass (kg)
    vehicle.ks: 900.0           # suspension spring (N/m)
    vehicle.cs: 7.5             # suspension damper (N s/m)
    vehicle.kt: 1250.0          # tire spring (N/m)
    vehicle.ct: 5.0             # tire damper (N s/m)
    vehicle.gravity: 9.81       # (m/s^2)
    # the rig's encoders: absolute plate positions and the suspension travel
    sensors.displacement: true
    # a rig's base moves centimetres and its actuator pushes tens of newtons
    max_road_height: 0.1
    max_force: 100.0
    rate_hz: 500.0
