"""Drives the simulated Ned with the real pyniryo client (argv[1] = port).

Prints one line per check and exits non-zero on the first failure.
"""
import math
import sys

from pyniryo import NiryoRobot, JointsPosition, PoseObject
from pyniryo.api.exceptions import NiryoRobotException

port = int(sys.argv[1])
robot = NiryoRobot()
robot._NiryoRobot__port = port  # pyniryo fixes 40001; the test uses an ephemeral port
robot.connect("127.0.0.1")


def check(name, cond, detail=""):
    if not cond:
        print(f"FAIL {name} {detail}", flush=True)
        sys.exit(1)
    print(f"ok {name}", flush=True)


def close(a, b, tol=1e-5):
    return all(abs(x - y) <= tol for x, y in zip(a, b)) and len(list(a)) == len(list(b))


check("needs calibration at start", robot.need_calibration() in (True, "True"))
robot.calibrate_auto()
check("calibrated", robot.need_calibration() in (False, "False"))
home = [0.0, 0.5, -1.25, 0.0, 0.0, 0.0]
check("starts at home", close(list(robot.get_joints()), home), str(robot.get_joints()))
q = [0.3, -0.2, 0.4, 0.5, -0.6, 0.7]
robot.move(JointsPosition(*q))
check("move joints", close(list(robot.get_joints()), q), str(robot.get_joints()))
p = robot.get_pose()
xyz = [p.x, p.y, p.z]
rpy = [p.roll, p.pitch, p.yaw]
# domain-facts §3 FK test vector for the Ned
check("get_pose position", close(xyz, [0.304158, 0.101930, 0.458601], 2e-6), str(xyz))
check("get_pose rpy", close(rpy, [1.219267, 0.327497, 0.589945], 2e-6), str(rpy))
fk = robot.forward_kinematics(JointsPosition(*home))
check("forward_kinematics home", close([fk.x, fk.y, fk.z, fk.pitch], [0.135129, 0.0, 0.213478, 0.75], 2e-6), str(fk))
ik = robot.inverse_kinematics(PoseObject(0.304158, 0.101930, 0.458601, 1.219267, 0.327497, 0.589945))
back = robot.forward_kinematics(ik)
check("inverse_kinematics round trip", close([back.x, back.y, back.z], xyz, 1e-5), str(back))
robot.move(PoseObject(0.25, 0.05, 0.30, 0.0, 0.8, 0.2))
p2 = robot.get_pose()
check("move pose", close([p2.x, p2.y, p2.z], [0.25, 0.05, 0.30], 1e-5), str(p2))
robot.move_to_home_pose()
check("home", close(list(robot.get_joints()), home))
robot.set_learning_mode(True)
check("learning mode", robot.get_learning_mode() in (True, "True"))
try:
    robot.move(JointsPosition(3.0, 0, 0, 0, 0, 0))
    check("limits refused", False)
except NiryoRobotException as e:
    check("limits refused", "limits" in str(e), str(e))
try:
    robot.get_digital_io_state()
    check("unknown command refused", False)
except NiryoRobotException as e:
    check("unknown command refused", "Unknown command" in str(e), str(e))
robot.close_connection()
print("ALL OK", flush=True)
