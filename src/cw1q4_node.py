#!/usr/bin/python3
"""rotation_converter: the cw1 rotation-conversion services (coursework Q4).

Services (names relative to the node's namespace, so remappable):
  quat2zyx        cw1/quat2zyx         quaternion (x, y, z, w) -> Z-Y-X Euler angles
                                       (x, y, z) with R = Rz(z)*Ry(y)*Rx(x), radians
  quat2rodrigues  cw1/quat2rodrigues   quaternion -> rotation vector theta*k, theta in [0, pi]
  rotmat2quat     cw1/rotmat2quat      9 numbers, row-major -> unit quaternion, w >= 0

All the mathematics is in cw1.rotations; this node only converts messages.
Invalid input (zero, NaN or inf quaternion; a matrix of the wrong length, with
non-finite entries, not orthonormal within 1e-6, or a reflection) is answered
with a rospy.ServiceException naming the problem, and the node keeps serving.
"""
import threading

import rospy
from geometry_msgs.msg import Quaternion
from std_msgs.msg import Float64

from cw1.rotations import matrix_to_quat, quat_to_rotvec, quat_to_zyx
from cw1.srv import (quat2rodrigues, quat2rodriguesResponse, quat2zyx,
                     quat2zyxResponse, rotmat2quat, rotmat2quatResponse)
from cw1_ros.node import init_node


def _convert(function, value):
    """Run a library conversion; its ValueError becomes a ServiceException.

    The library's message already says what was wrong ("quaternion has zero
    norm", "rotation matrix is a reflection (det = -1)", ...); rospy sends it to
    the client as "service cannot process request: <message>".
    """
    try:
        return function(value)
    except ValueError as exc:
        rospy.logdebug("rejected request: %s", exc)
        raise rospy.ServiceException(str(exc)) from None


def _quaternion(msg):
    return (msg.x, msg.y, msg.z, msg.w)


class _Responses(threading.local):
    """One response message per service and per connection thread, refilled for each request.

    rospy runs each client connection in its own thread and serialises a handler's return
    value in that thread before it reads the next request, so a response is never refilled
    while it is being sent; building three Float64 and a response per call costs more than
    the conversion itself.
    """

    def __init__(self):
        self.zyx = quat2zyxResponse(Float64(), Float64(), Float64())
        self.rodrigues = quat2rodriguesResponse(Float64(), Float64(), Float64())
        self.quat = rotmat2quatResponse(Quaternion())


_responses = _Responses()


def handle_quat2zyx(req):
    res = _responses.zyx
    res.x.data, res.y.data, res.z.data = _convert(quat_to_zyx, _quaternion(req.q)).tolist()
    return res


def handle_quat2rodrigues(req):
    res = _responses.rodrigues
    res.x.data, res.y.data, res.z.data = _convert(quat_to_rotvec, _quaternion(req.q)).tolist()
    return res


def handle_rotmat2quat(req):
    res = _responses.quat
    q = res.q
    q.x, q.y, q.z, q.w = _convert(matrix_to_quat, tuple(req.R.data)).tolist()
    return res


def main():
    init_node("rotation_converter")
    rospy.Service("quat2zyx", quat2zyx, handle_quat2zyx)
    rospy.Service("quat2rodrigues", quat2rodrigues, handle_quat2rodrigues)
    rospy.Service("rotmat2quat", rotmat2quat, handle_rotmat2quat)
    rospy.loginfo("rotation_converter: serving quat2zyx, quat2rodrigues, rotmat2quat")
    rospy.spin()


if __name__ == "__main__":
    main()
