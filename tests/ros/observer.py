"""A third ROS node for the tests: records, with the wall-clock time of arrival, every
message on the robot's command topics, the joint states' names and velocities and the object
on the cup (taskprio's sim), one JSON
line each (flushed), so a test can see what the robot received even while the simulator
node is frozen (SIGSTOP).

    python observer.py OUT.jsonl [JOINT_STATES_TOPIC WHEEL_TOPIC ARM_TOPIC]
"""

from __future__ import annotations

import json
import sys
import time

import rospy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String


def main() -> None:
    out = open(sys.argv[1], "w", buffering=1)  # noqa: SIM115 - line-buffered log
    js, wheels, arm = (sys.argv[2:5] if len(sys.argv) >= 5 else (
        "/turtlebot/joint_states", "/turtlebot/kobuki/commands/wheel_velocities",
        "/turtlebot/swiftpro/joint_velocity_controller/command"))
    rospy.init_node("taskprio_test_observer", disable_signals=False)

    def command(topic: str):
        def cb(msg: Float64MultiArray) -> None:
            out.write(json.dumps({"t": time.time(), "topic": topic, "data": list(msg.data),
                                  "label": msg.layout.dim[0].label if msg.layout.dim else ""})
                      + "\n")
        return cb

    def joints(msg: JointState) -> None:
        out.write(json.dumps({"t": time.time(), "topic": js, "name": list(msg.name),
                              "velocity": list(msg.velocity)}) + "\n")

    rospy.Subscriber(wheels, Float64MultiArray, command(wheels), tcp_nodelay=True)
    rospy.Subscriber(arm, Float64MultiArray, command(arm), tcp_nodelay=True)
    rospy.Subscriber(js, JointState, joints, tcp_nodelay=True)
    held = "/taskprio_sim/held_object"
    rospy.Subscriber(held, String, lambda msg: out.write(json.dumps(
        {"t": time.time(), "topic": held, "data": msg.data}) + "\n"))
    out.write(json.dumps({"t": time.time(), "topic": "ready"}) + "\n")
    rospy.spin()


if __name__ == "__main__":
    main()
