mpic list                                           # the built-in scenarios
mpic run rectangle_hri                              # one scenario, all its laws: logs, summaries, figures in runs/
mpic run rectangle_position --out runs --law mpic --set bounds.position_upper=[0.0,.inf,.inf] \
    --set controller.mpic.impedance.K=[300,300,50] --set plant.tool.mass=1.2
mpic run my_scenario.yaml --config overrides.yaml --out runs
mpic run rectangle_hri --law mpic --mcap                # also log.mcap: ROS 2 messages for Foxglove, PlotJuggler
mpic reproduce --out results                        # everything, with REPORT.md
mpic reproduce --out results --quick                # the short versions: seconds, for CI
mpic reproduce --out results --robot panda          # the whole report on another arm
