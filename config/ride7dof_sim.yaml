# Parameters of the ride7dof_sim node, every one with its default value.
# Use: ride7dof_sim --ros-args --params-file config/ride7dof_sim.yaml -p name:=value
# All are read once at start-up (read-only while the node runs). The vehicle is the full car;
# another vehicle.layout takes only its own vehicle.* parameters: see
# config/ride7dof_rig_quarter.yaml for a quarter car.
# Keyed /** (every node) so that the values apply whatever the namespace or the node name
# (ros2 launch ride7dof_ros sim.launch.py namespace:=car1 params_file:=...).
/**:
  ros__parameters:
    # built-in scenario name or path of a scenario YAML file; after it the road stays flat at its
    # last heights
    scenario: 'paper_pitch_test'
    # step and publication rate (Hz), 1 to 100000
    rate_hz: 1000.0
    # simulated seconds per wall-clock second; 0 runs as fast as possible; /clock is published
    # whenever it is not 1
    real_time_factor: 1.0
    # how the loop waits for a deadline: sleep, hybrid (sleep, then spin for the last spin_margin
    # seconds) or spin
    wait_strategy: 'hybrid'
    # spin time before a deadline with wait_strategy hybrid (s)
    spin_margin: 0.0007
    # lag behind the deadline (s) beyond which steps are computed but not published (counted as
    # skipped) until the loop is back on time
    max_lag: 1.0
    # simulated time after which the node exits with 0 (s); 0 = run until stopped
    duration: 0.0
    # publish /clock also in real time (always when real_time_factor != 1)
    publish_clock: false
    # actuator forces drop to zero when no valid actuator/forces message came for this long (s,
    # wall clock)
    actuator_timeout: 0.5
    # road/wheel_heights values beyond +-this are rejected (m)
    max_road_height: 1.0
    # actuator/forces values beyond +-this are rejected (N)
    max_force: 100000.0
    # at most one warning per topic and reason per period (s)
    warn_period: 2.0
    # when the state leaves its physical range: reset (reset to rest on the current road, zero the
    # forces, go on) or stop (exit with code 3). The range: heave from the mean road and each wheel
    # from its road within 1 m, roll and pitch within 0.5 rad, each beyond the most that roads
    # within max_road_height (or the scenario's) can produce in the linear model; the limits are on
    # /diagnostics
    on_divergence: 'reset'
    # period of /diagnostics (s, wall clock)
    diagnostics_period: 1.0
    # period of vehicle/speed (s, simulated time)
    speed_period: 0.1
    # before starting, wait up to this long (s) until the first sensor topic (imu/body;
    # accel/sprung/<c> for a quarter car) has a subscriber (e.g. ros2 bag record), so that it does
    # not miss sample 0
    wait_for_subscribers: 0.0
    # record every published topic to this new rosbag2/MCAP directory (empty: no recording)
    record_path: ''
    # record /diagnostics too (with record_path)
    record_diagnostics: false
    # publication rate of imu/body (Hz): rate_hz divided by a whole number, stamps on the
    # integration grid; 0 = rate_hz
    imu_rate_hz: 0.0
    # publication rate of accel/sprung/* (Hz), as imu_rate_hz; 0 = rate_hz
    sprung_rate_hz: 0.0
    # publication rate of accel/unsprung/* (Hz), as imu_rate_hz; 0 = rate_hz
    unsprung_rate_hz: 0.0
    # publication rate of displacement/* and suspension/travel (Hz), as imu_rate_hz; 0 = rate_hz
    displacement_rate_hz: 0.0
    # run the loop thread with SCHED_FIFO at this priority (1-99) where the system permits it (a
    # log line says whether it does; it then spins at most 0.1 ms before a deadline, whatever
    # wait_strategy); 0 = the normal scheduler
    realtime_priority: 10
    # also publish the displacement sensors at the layout's corners: displacement/sprung,
    # displacement/unsprung and suspension/travel (sensor_msgs/JointState, one prismatic joint per
    # corner)
    sensors.displacement: false
    # publish odom (nav_msgs/Odometry, odom -> base_link): the body heave, roll and pitch and
    # their rates, every step
    ground_truth.odom: false
    # publish joint_states (sensor_msgs/JointState): the suspension travel from static
    # (compression +) and its rate per corner, joints suspension_<c>, every step
    ground_truth.joint_states: false
    # publish tire/loads (std_msgs/Float64MultiArray): the static plus dynamic vertical tire load
    # per corner (N), corner order, every step
    ground_truth.tire_loads: false
    # add sensor noise and bias (noise.* parameters)
    noise: true
    # accelerometer white noise per sample (m/s^2)
    noise.accel_std: 0.05
    # gyro white noise per sample (rad/s)
    noise.gyro_std: 0.002
    # std of the constant accelerometer bias (m/s^2)
    noise.accel_bias_std: 0.02
    # std of the constant gyro bias (rad/s)
    noise.gyro_bias_std: 0.001
    # displacement and travel white noise per sample (m)
    noise.disp_std: 0.0001
    # std of the constant displacement and travel offset (m)
    noise.disp_bias_std: 0.0002
    # seed of the noise generator
    noise.seed: 0
    # body IMU position (x, y, z) from the CG (m)
    imu_position: [0.0, 0.0, 0.0]
    # offsets of the body accelerometers from the corner points, 3 numbers (x, y, z, body frame, m)
    # per corner of the layout in corner order: 12 for the full car, 3 for a quarter car
    sprung_offsets: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    # full, half_pitch, half_roll or quarter (INTERFACE.md "Layouts"). The vehicle.* defaults below
    # are those of the full car; another layout takes the vehicle.* parameters it uses, per axle
    # for half_pitch and axle-free (vehicle.mu, ks, cs, kt, ct) for half_roll and quarter, with its
    # nominal share as defaults (VehicleParams.nominal), and refuses the others
    vehicle.layout: 'full'
    # sprung mass (kg)
    vehicle.mass: 1250.0
    # roll inertia of the sprung mass (kg m^2)
    vehicle.ixx: 289.0
    # pitch inertia of the sprung mass (kg m^2)
    vehicle.iyy: 3300.0
    # CG to front axle (m); the wheelbase stays
    vehicle.l_f: 1.04
    # track width (m)
    vehicle.track: 1.5
    # wheelbase (m)
    vehicle.wheelbase: 2.6
    # front unsprung mass per corner (kg)
    vehicle.mu_front: 50.0
    # rear unsprung mass per corner (kg)
    vehicle.mu_rear: 50.0
    # front spring rate per corner (N/m)
    vehicle.ks_front: 17900.0
    # rear spring rate (N/m)
    vehicle.ks_rear: 17900.0
    # front damping per corner (N s/m)
    vehicle.cs_front: 3100.0
    # rear damping (N s/m)
    vehicle.cs_rear: 3100.0
    # front tire stiffness per corner (N/m)
    vehicle.kt_front: 23000.0
    # rear tire stiffness (N/m)
    vehicle.kt_rear: 23000.0
    # gravitational acceleration (m/s^2)
    vehicle.gravity: 9.81
    # front tire damping per corner (N s/m)
    vehicle.ct_front: 0.0
    # rear tire damping (N s/m)
    vehicle.ct_rear: 0.0
    # half_roll and quarter: unsprung mass per wheel (kg)
    # vehicle.mu: (not set for the full car)
    # half_roll and quarter: spring rate per wheel (N/m)
    # vehicle.ks: (not set for the full car)
    # half_roll and quarter: damping per wheel (N s/m)
    # vehicle.cs: (not set for the full car)
    # half_roll and quarter: tire stiffness per wheel (N/m)
    # vehicle.kt: (not set for the full car)
    # half_roll and quarter: tire damping per wheel (N s/m)
    # vehicle.ct: (not set for the full car)
