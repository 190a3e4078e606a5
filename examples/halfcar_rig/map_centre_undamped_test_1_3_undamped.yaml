# Import map of the half-car rig's drop test centre_undamped_test_1_3_undamped
# (written by make_maps.py; see README.md beside it):
# `ride7dof import examples/halfcar_rig/map_centre_undamped_test_1_3_undamped.yaml --out REC`.
# The LabVIEW file (read gzip-compressed) holds four LVDT displacements in mm at 5 kHz, each
# with the X_Value time column; they become the half_roll layout's displacement channels of
# corners l (left, LH) and r (right, RH), in m (scale 0.001). A drop test is a free response:
# no road, the model starts from the measured state (no_road). The recording starts at the
# release (start: release: the last sample before an LVDT leaves its held value by more than
# five noise floors), each position measured from its settled value at the run's end
# (equilibrium: settled), and is decimated to 500 Hz behind the importer's anti-alias FIR.
vehicle: ../../config/rig_halfcar.yaml
rate: 500
no_road: true
start: release
equilibrium: settled
sources:
  - file: ../../../shared/data/halfcar_rig/centre_undamped_test_1_3_undamped.lvm.gz
    channels:
      disp_sprung_l: {column: 'Disp Sprung LH (Filtered)', scale: 0.001}
      disp_sprung_r: {column: 'Disp Sprung RH (Filtered)', scale: 0.001}
      disp_unsprung_l: {column: 'Disp Unsprung LH (Filtered)', scale: 0.001}
      disp_unsprung_r: {column: 'Disp Unsprung RH (Filtered)', scale: 0.001}
