# A quick sweep to try the command (seconds): the paper's circle at three frequencies for the
# serial 1-RPR and the parallel 3-RPR, the paper's 0.1 s window at 10 kHz output.
# Run:  rpr-flex sweep msg_config/studies/quick.yaml --report
name: quick
description: >
  The paper's Eq (22) circle at 5, 10 and 15 Hz for the 1-RPR and the 3-RPR (default
  parameters): a six-point sweep to try `rpr-flex sweep` and `rpr-flex sweep-report`.
manipulators: [1rpr, 3rpr]
duration: 0.1              # s, the paper's window
rate: 10000                # Hz
axes:
  trajectory.frequency: [5, 10, 15]    # Hz
