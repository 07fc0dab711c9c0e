mpic play rectangle_hri                       # the arm in MuJoCo's viewer, the controller at the wall clock
mpic play rectangle_hri --law impedance --hold --out my_session --mcap
xvfb-run -a mpic play --duration 5 --push 1.0,2.5,30,0,0   # no display: a virtual one, a scripted push
