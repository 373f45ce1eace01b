"""upper_body_tracker: the decoupled controller's upper half. PD tracking of the re-timed
reference: each /top/target becomes a /joint_command for the 15 upper joints (robot gains),
stamped like the target (so a lockstep sim knows which state it answers)."""

from __future__ import annotations

from top_core.robots import get_robot
from top_msgs.msg import JointCommand, MotionTarget
from top_ros import qos
from top_ros.conversions import named_joint_array
from top_ros.node import TopNode, run


class UpperBodyTracker(TopNode):
    def __init__(self, **kwargs):
        super().__init__("upper_body_tracker", **kwargs)
        self.robot = get_robot()
        self.names = list(self.robot.upper_joint_names)
        idx = self.robot.upper_indices
        self.kp = self.robot.kp[idx].tolist()
        self.kd = self.robot.kd[idx].tolist()
        self.pub = self.create_publisher(JointCommand, "/joint_command", qos.CONTROL_OUT)
        self.create_subscription(MotionTarget, "/top/target", self.on_target, qos.CONTROL)
        self.set_state("running", ready=True)

    def on_target(self, msg: MotionTarget) -> None:
        try:
            q = named_joint_array("position", msg.joint_names, msg.position, self.names)
            dq = named_joint_array("velocity", msg.joint_names, msg.velocity, self.names)
        except Exception as e:
            self.reject("/top/target", type(e).__name__, str(e))
            return
        self.accept()
        self.pub.publish(
            JointCommand(
                header=msg.header,
                joint_names=self.names,
                position=q.tolist(),
                velocity=dq.tolist(),
                kp=self.kp,
                kd=self.kd,
            )
        )


def main(args=None) -> None:
    raise SystemExit(run(UpperBodyTracker, args))


if __name__ == "__main__":
    main()
