# LAMB ball-screw X-Y table (thesis Ch. 5, Tables 5.1-5.4), Siemens 1FT6084 motors in torque mode.
name: lamb_xy
description: ball-screw LAMB X-Y table of the controller comparison (Ch. 5)
kinematics: xy_table
sample_time_s: 0.001
# Strokes 0.64 m x 0.40 m (Sec. 5.1). The kinematic limits are not given in the thesis; these are
# conservative values for a ball-screw table, not measured ones.
axes:
  x: {unit: mm, stroke: [0.0, 640.0], velocity: 500.0, acceleration: 5000.0, jerk: 1.0e5}
  y: {unit: mm, stroke: [0.0, 400.0], velocity: 500.0, acceleration: 5000.0, jerk: 1.0e5}
# Table 5.1 (equivalent inertia and damping at the motor). The conversion to the normalized plant
# (Ka Kt, screw lead) is the control issue's to settle; see nurbs_cnc/core/control.
plant:
  dac_limit_V: 10.0
  encoder_resolution: {x: 0.001, y: 0.001}
  axes:
    x: {J_kgm2: 0.030, B_Nms_per_rad: 0.0253}
    y: {J_kgm2: 0.022, B_Nms_per_rad: 0.0237}
controller: {type: loop_shaping, crossover_rad_s: {x: 20.0, y: 15.0}, phase_margin_deg: 60.0}
