name: workspace
description: 'The paper''s 30 mm circle at 10 Hz (phi_p = pi/4, from rest), its centre
  placed on a 10 mm grid wherever the whole circle stays inside the workspace of all
  three manipulators (the 3-RPR''s is the smallest), for the 1-, 2- and 3-RPR with
  the default parameters; 0.1 s window at the study''s 10 kHz output.

  '
manipulators:
- 1rpr
- 2rpr
- 3rpr
duration: 0.1
rate: 10000
window: 0.1
axes:
  trajectory.centre:
    workspace_spacing: 0.01
metrics:
- max_deviation_mm
- mean_deviation_mm
- rms_deviation_mm
- max_tip_deflection_mm
- peak_actuator_force_N
- peak_actuator_torque_Nm
- first_natural_frequency_Hz
