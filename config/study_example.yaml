# A ride-comfort study for `ride7dof sweep` (docs/sweep.md): the nominal car (Table 1) on ISO
# 8608 roads of classes B to D, three road seeds each, over speed and the front and rear damping.
# 5 speeds x 3 classes x 6 x 2 dampings x 3 seeds = 540 runs of 20 s at 200 Hz.
#   .venv/bin/ride7dof sweep config/study_example.yaml --out out/study
name: damping_vs_speed
vehicle: vehicle_nominal.yaml     # relative to this file; any layout, or a model file
rate_hz: 200                      # Hz; ISO 2631-1 W_k ends at 80 Hz, below the 100 Hz Nyquist
duration: 20.0                    # s of each ISO 8608 run
batch_size: 50                    # runs per Dask task
scenarios:
  - iso8608: {seeds: [1, 2, 3]}   # one road per seed and class, the same at every speed
sweep:
  mode: grid
  speed: [10, 30, 5]              # m/s: 10, 15, 20, 25, 30
  road_class: [B, C, D]
  cs_front: [1500, 6000, 6, log]  # N s/m
  cs_rear: [2000, 4000, 2]        # N s/m
