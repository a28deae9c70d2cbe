"""taskprio: task-priority kinematic control of a Turtlebot 2 + uArm Swift Pro."""
