# 2-RPR: defaults of shared/PARAMETERS.md (reconstruction of the paper's lost Table 1).
# SI units. "paper" = stated in the paper; "assumed"/"calibrated" = see docs/parameters.md.
name: 2-RPR
link:                       # flexible intermediate links B_iC_i, solid round aluminium rod
  length: 0.2               # m, l (paper)
  diameter: 0.0101579473    # m, d (calibrated: reproduces the paper's 1-RPR/3-RPR max deviations)
  youngs_modulus: 7.0e+10   # Pa, E (assumed, aluminium)
  density: 2700.0           # kg/m^3 (assumed, aluminium)
cylinder:
  inertia: 2.7e-3           # kg m^2, I_c about A_i (assumed)
platform:
  side: 0.1                 # m, b (paper); r_PC = b/sqrt(3)
  mass: 0.5094586           # kg, m_p (calibrated)
  inertia: 4.24549e-4       # kg m^2, I_p = m_p b^2/12 about P (assumed)
chains:                     # base joints A_i: equilateral triangle, side 0.6 m, centred at O (assumed)
  - base_joint: [0.30000000000000004, -0.1732050807568877]   # m, A_1
    attachment_angle: -0.5235987755982988   # rad, phi_1 (paper)
  - base_joint: [0.0, 0.34641016151377546]   # m, A_2
    attachment_angle: 1.5707963267948966   # rad, phi_2 (paper)
driven_chain: 1             # rho_1, theta_1 (and phi_p) are driven, Eqs (23)-(25)
trajectory:                 # Eq (22)
  radius: 0.03              # m, R
  frequency: 10.0           # Hz, f
  orientation: 0.7853981633974483   # rad, phi_p = pi/4
  centre: null              # m; null = (-R, 0): the circle starts at O
model:
  modes: 3                  # r (paper)
  damping_ratio: 0.0        # paper: no damping
  axial_velocity_term: false  # paper's Eq (12) drops -w*theta_dot
load:                       # external platform load F_e (none in the paper)
  force: [0.0, 0.0]         # N
  torque: 0.0               # N m
  harmonic_force: [0.0, 0.0]  # N, amplitude of F sin(2 pi f_h t + phase)
  harmonic_torque: 0.0      # N m
  harmonic_frequency: 0.0   # Hz
  harmonic_phase: 0.0       # rad
solver:
  method: auto              # auto (dop853 undamped, radau from model.damping_ratio 0.005) | dop853 | radau
  # rtol, atol unset: the method's defaults for the damping, chosen by the error budget (docs/performance.md)
  max_constraint_residual: 1.0e-9   # m
study:
  window: 0.1               # s (paper: the first 100 ms)
actuation:                  # who moves the robot (docs: effort mode)
  mode: prescribed          # prescribed (paper: Eqs 23-25 drive rho_d, theta_d, phi_p) | effort
  joints: null              # actuated joints, null = [rho_d, theta_d, phi_p]
  limits: null              # |effort| per joint, N (rho_i) / N m (theta_i, phi_p); null = none
  initial_state: trajectory  # trajectory (on the reference, its rates) | rest (start pose, still)
