# Gain set "tuned" (the defaults). How they were chosen (scripts in tests/ reproduce the figures):
#   Computed-torque PID (inverse dynamics and robust): the error dynamics of eq. (9),
#   s^3 + K_D s^2 + K_P s + K_I, placed as a triple pole at -30 rad/s: K_D = 3w, K_P = 3w^2,
#   K_I = w^3 with w = 30 rad/s (about 5 Hz; a decade under the 1 kHz loop and above the
#   1-2 Hz of base shake). Raising w to 40 rad/s gained little on the paper's trapezoid.
#   Robust: rho = 2 rad/s^2, epsilon = 0.04, P = I. With this PID, Q is small and the boundary
#   layer is rarely left during tracking; w acts on large errors (start-up, base jolts).
#   Adaptive: Lambda = 20 1/s, K_D = 10 N m s/rad (s-loop pole K_D/D about 100 rad/s);
#   K_m = 0.002 on the inertias (Gamma = 500), 0.2 on the elevation first moments, 0.01 on
#   friction. Larger Gamma (K_m = 0.001) made pi_hat wander and, at 0.0005, destabilized the
#   1 kHz loop (D_hat Lambda acts as a derivative gain). Products of inertia and the first
#   moments an upright base cannot excite are frozen at their nominal values (.inf).
gimbal_controller:
  ros__parameters:
    inverse_dynamics:
      kp: [2700.0, 2700.0]
      kd: [90.0, 90.0]
      ki: [27000.0, 27000.0]
    robust:
      kp: [2700.0, 2700.0]
      kd: [90.0, 90.0]
      ki: [27000.0, 27000.0]
      rho: 2.0
      epsilon: 0.04
      p_scale: 1.0
      mass_matrix_estimate: nominal
    adaptive:
      lambda: [20.0, 20.0]
      kd: [10.0, 10.0]
      #    J_az0 J_az90 Jxz  Jxy  Jyz  J_el  h1x  h1y  h1z  h2x h2y  h2z fc_az fc_el b_az b_el
      km: [0.002, 0.002, .inf, .inf, .inf, 0.002, .inf, .inf, .inf, 0.2, .inf, 0.2, 0.01, 0.01, 0.01, 0.01]
