"""A bag written directly from an offline model run (no ROS graph), with the topics the
analysis reads: the analysis of it must give the model's own figures."""
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from rpr_flex_ros import topics
from rpr_flex_ros.bag.writer import PACKAGE_RECORD, BagWriter, package_metadata


def stamp(t: float) -> Time:
    ns = round(t * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def pose(t, x, y, phi) -> PoseStamped:
    import math
    p = PoseStamped()
    p.header.stamp, p.header.frame_id = stamp(t), topics.BASE_FRAME
    p.pose.position.x, p.pose.position.y = float(x), float(y)
    p.pose.orientation.z, p.pose.orientation.w = math.sin(phi / 2), math.cos(phi / 2)
    return p


def write(path, res, name: str, skip=(), platform_joint=True) -> None:
    """Bag of a solver Result; topics named in `skip` are left out; platform_joint=False
    writes /rpr/joint_states as before phi_p joined it (rho_i, theta_i only)."""
    m = res.manipulator
    lay = res.layout
    with BagWriter(path) as bag:
        bag.add_metadata(PACKAGE_RECORD, package_metadata(name, m.to_dict()))
        chans = {t.name: bag.add_topic(t.name, t.type) for t in
                 (topics.PLATFORM_POSE, topics.REFERENCE_POSE, topics.TIP_DEFLECTION,
                  topics.JOINT_STATES) if t.name not in skip}
        d = m.driven_chain - 1
        joints = len(topics.joint_names(m.n)) - (0 if platform_joint else 1)
        for k, t in enumerate(res.t):
            effort = [0.0] * (2 * m.n + 1)
            effort[d], effort[m.n + d], effort[-1] = res.actuator[k]
            position = ([float(res.x[k, lay.rho(i)]) for i in range(m.n)]
                        + [float(res.x[k, lay.theta(i)]) for i in range(m.n)]
                        + [float(res.pose[k, 2])])
            msgs = {
                topics.PLATFORM_POSE.name: pose(t, *res.pose[k]),
                topics.REFERENCE_POSE.name: pose(t, *res.reference[k]),
                topics.TIP_DEFLECTION.name: JointState(
                    header=pose(t, 0, 0, 0).header, name=topics.link_names(m.n),
                    position=list(res.tip_deflection[k]), velocity=list(res.tip_rate[k])),
                topics.JOINT_STATES.name: JointState(
                    header=pose(t, 0, 0, 0).header, name=topics.joint_names(m.n)[:joints],
                    position=position[:joints], effort=[float(e) for e in effort[:joints]]),
            }
            for topic, ch in chans.items():
                bag.write(ch, serialize_message(msgs[topic]), log_time=10**18 + k)
