mpic franka --list                                   # the FR3 scenarios
mpic franka fr3_push --sim                           # franky-sim's FR3 in its own process, a person pushing from it
mpic franka fr3_rectangle_hri --sim --mcap --out runs
mpic franka fr3_rectangle_hri --ip 172.16.0.2        # a real FR3: says what it will do and asks first
mpic franka fr3_rectangle_hri --ip 172.16.0.2 --yes --no-move
