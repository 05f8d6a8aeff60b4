# Gain set "paper": the values of the paper's section 6, for reproducing Fig. 9-12.
#   Inverse dynamics / robust: K_P = diag(20, 20), K_D = diag(5, 5), K_I = diag(0.4, 0.2)
#   Robust: rho = 10, epsilon = 0.04, P = I (the printed Q is the P = I solution; the text's
#           "P = diag(10)" gives ten times that Q).
#   Adaptive: Lambda = diag(5, 5), K_D = diag(2.5, 2.5), K_m = 0.01 per inertia/friction
#           parameter. The paper adapts two parameters; our regressor also carries gravity
#           first moments (columns scale with g = 9.81), whose K_m is scaled by about g^2 to 1.0
#           so that the adaptation speed is comparable; products of inertia and the first moments
#           that an upright base cannot excite are frozen (.inf).
gimbal_controller:
  ros__parameters:
    inverse_dynamics:
      kp: [20.0, 20.0]
      kd: [5.0, 5.0]
      ki: [0.4, 0.2]
    robust:
      kp: [20.0, 20.0]
      kd: [5.0, 5.0]
      ki: [0.4, 0.2]
      rho: 10.0
      epsilon: 0.04
      p_scale: 1.0
      mass_matrix_estimate: nominal
    adaptive:
      lambda: [5.0, 5.0]
      kd: [2.5, 2.5]
      #    J_az0 J_az90 Jxz  Jxy  Jyz  J_el h1x  h1y  h1z  h2x h2y  h2z fc_az fc_el b_az b_el
      km: [0.01, 0.01, .inf, .inf, .inf, 0.01, .inf, .inf, .inf, 1.0, .inf, 1.0, 0.01, 0.01, 0.01, 0.01]
