hello, robot
