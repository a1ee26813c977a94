# The fan on the linear-motor X-Y table (Sec. 4.7, Table 4.3 plant, loop shaping at 10 Hz).
# nurbs-cnc run --program fan_toolpath --params-file config/params/fan_xy.yaml [--bag DIR]
# nurbs-cnc simulate fan_toolpath --params-file config/params/fan_xy.yaml -o DIR
/**:
  ros__parameters:
    machine: xy_table
    controller: loop_shaping
    feedforward: ""
    v_max: 200.0              # fan feed study of seed_cases.yaml
    a_max: 4905.0
    j_max: 50000.0
    chord_error: 0.001
    k_star: 2.0
    settle_time: 0.3
