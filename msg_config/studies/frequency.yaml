# Frequency study (issue 5): the paper's 30 mm circle driven at 2..30 Hz, for the serial
# 1-RPR and the parallel 2-RPR and 3-RPR, at five payloads (platform masses) around the
# calibrated 0.509 kg. Run:  rpr-flex sweep msg_config/studies/frequency.yaml --report
name: frequency
description: >
  The paper's Eq (22) circle (R = 30 mm, phi_p = pi/4, starting at O from rest) driven at
  2 to 30 Hz, for the 1-, 2- and 3-RPR with the default (reconstructed) parameters, at five
  platform masses. Each point is the paper's 0.1 s study window at the study's 10 kHz output.
manipulators: [1rpr, 2rpr, 3rpr]
duration: 0.1              # s, the paper's window
rate: 10000                # Hz, study.STUDY_RATE: peaks under-read by < 1e-4 mm
window: 0.1                # s
axes:
  trajectory.frequency: {start: 2, stop: 30, step: 1}     # Hz
  platform.mass: [0.1, 0.25, 0.5094586, 0.75, 1.0]       # kg (0.5094586 = calibrated default)
metrics: [max_deviation_mm, mean_deviation_mm, rms_deviation_mm, max_tip_deflection_mm,
          peak_actuator_force_N, peak_actuator_torque_Nm, first_natural_frequency_Hz]
