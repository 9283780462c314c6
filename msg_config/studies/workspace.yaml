# Workspace study (issue 5): the paper's 30 mm / 10 Hz circle moved across the common
# (3-RPR) workspace on a 10 mm grid of centres, for all three manipulators.
# Run:  rpr-flex sweep msg_config/studies/workspace.yaml --report
name: workspace
description: >
  The paper's 30 mm circle at 10 Hz (phi_p = pi/4, from rest), its centre placed on a 10 mm
  grid wherever the whole circle stays inside the workspace of all three manipulators (the
  3-RPR's is the smallest), for the 1-, 2- and 3-RPR with the default parameters; 0.1 s
  window at the study's 10 kHz output.
manipulators: [1rpr, 2rpr, 3rpr]
duration: 0.1              # s
rate: 10000                # Hz
window: 0.1                # s
axes:
  trajectory.centre: {workspace_spacing: 0.01}   # m
metrics: [max_deviation_mm, mean_deviation_mm, rms_deviation_mm, max_tip_deflection_mm,
          peak_actuator_force_N, peak_actuator_torque_Nm, first_natural_frequency_Hz]
