# Overlay (run_stack.sh --overlay encoder_19bit): the joint states come from a 19-bit encoder
# (524 288 counts per revolution, 0.012 mrad per count; a precision gimbal encoder).
# The rates are differenced from the counts through a 2 ms low-pass.
# The plant is integrated exactly as before; only what the controller and the stabilizer read
# changes. Used by the main job to show where the robust law's torque gets busier than the
# adaptive law's (paper Fig. 10b/12b against 10c/12c).
gimbal_sim:
  ros__parameters:
    encoder.resolution_bits: 19
    encoder.velocity_filter_tau_s: 0.002
