# The thesis' 5-axis spiral (Sec. 4.7, Eq. 4.96) on the table-tilting A/C machine.
# Used by `nurbs-cnc demo`, `nurbs-cnc simulate --params-file` and the nodes (--ros-args --params-file).
# nurbs-cnc run --program spiral --params-file config/params/spiral_5axis.yaml [--bag DIR] (what `demo` runs)
/**:
  ros__parameters:
    machine: five_axis_trt
    branch: negative          # the thesis' A(u) = -acos(sin(u)/sqrt(5)) <= 0
    controller: loop_shaping  # 15 Hz, 60 deg (machine default)
    # Inverse-plant velocity + acceleration feedforward (Ch. 5): without it ("" = the machine's
    # setting, none) the 15 Hz loops lag the 141 mm/s spiral by up to 1.3 mm at the tool tip and
    # the lag overshoots the Z and A velocity limits by 2-4 %; with it the tool tip stays within
    # 1 um of the reference (the thesis reports 40 um).
    feedforward: velocity_acceleration
    a_max: 1000.0             # tangential limits of seed_cases.yaml
    j_max: 10000.0
    v_max: 200.0
    settle_time: 0.3
# The fit of the spiral's 100 CL points (nurbs_cnc/examples/spiral.py): the thesis' cubic with 21
# control points, no chord tolerance, no jerk weight (the helix' own jerk would shrink it beyond e_max).
/cnc/fitter:
  ros__parameters:
    degree: 3
    initial_control_points: 21
    alpha: 0.0
    tol_chord: 0.0
    tol_position: 0.02
    tol_orientation: 0.001
