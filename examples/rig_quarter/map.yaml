# Import map of one run of the quarter-car rig (INTERFACE.md "Import map"), for the files that
# examples/rig_quarter/rig_files.py writes into a run's folder: `ride7dof import map.yaml --out
# REC`. The three time/value pairs of positions.csv share their header "Time (s)", so the
# columns are named by index (0-based); the positions are in mm (scale 0.001 to m) and each is
# measured from where the run starts (the importer subtracts its first value, the encoders'
# home readings). The force is the commanded one, in N.
vehicle: ../rig_quarter.yaml   # the rig's nominal parameters: a quarter layout, corner q
rate: 500
speed: 0.0
sources:
  - file: positions.csv
    time: 0
    channels:
      road_q: {column: 1, scale: 0.001}
      disp_unsprung_q: {column: 3, time: 2, scale: 0.001}
      disp_sprung_q: {column: 5, time: 4, scale: 0.001}
  - file: force.csv
    time: 0
    channels:
      force_q: {column: 'Actuator force command'}
