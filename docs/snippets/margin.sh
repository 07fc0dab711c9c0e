# The bounds on the command only (the paper's): no margin
mpic run rectangle_hri --set controller.margin.enabled=false
# A larger gain, the walls and half-spaces without a margin, a floor of 0.1 mm near a bound
mpic run rectangle_hri --set controller.margin.gain=2 --set controller.margin.halfspaces=false \
  --set controller.margin.position_floor=0.0001
