# A stiffness pumped in phase with the displacement, with the energy tank (the default) and without it
mpic run pumped_stiffness
mpic run pumped_stiffness --set controller.tank.enabled=false
# A smaller tank: the person can get out at most 0.2 J more than they put in
mpic run variable_impedance --set controller.tank.initial=0.2 --set controller.tank.maximum=0.4
# The port inequality over randomized impedance schedules, pushes and walls
mpic campaign passivity --episodes 50
