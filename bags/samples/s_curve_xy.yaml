# The committed sample run (bags/samples/README.md): the fan's run settings on the X-Y table, and the
# fit of the 121-point S-curve. alpha = 1e-10: at the thesis' 1e-8 the jerk term holds this 146 mm
# path 0.025 mm off its points however many control points the fit adds (the tolerance loop stalls);
# the jerk integral over u in [0, 1] grows with the path length and the sharpness of its turns.
/**:
  ros__parameters:
    machine: xy_table
    controller: loop_shaping
    feedforward: velocity_acceleration
    v_max: 200.0
    a_max: 4905.0
    j_max: 50000.0
    chord_error: 0.001
    k_star: 2.0
    settle_time: 0.3
/cnc/fitter:
  ros__parameters:
    alpha: 1.0e-10
