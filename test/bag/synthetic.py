"""A bag written directly from an offline model run (no ROS graph), with the topics the
analysis reads: the analysis of it must give the model's own figures."""
from rclpy.serialization import serialize_message

from rpr_flex_ros import topics
from rpr_flex_ros.bag.writer import PACKAGE_RECORD, BagWriter, package_metadata
from rpr_flex_ros.nodes import messages


def write(path, res, name: str, skip=(), platform_joint=True, then=(), **writer) -> None:
    """Bag of a solver Result; topics named in `skip` are left out; platform_joint=False
    writes /rpr/joint_states as before phi_p joined it (rho_i, theta_i only); `then`:
    further Results of the same manipulator recorded after it, each from t = 0 again (as
    after a simulator reset); `writer`: BagWriter options (chunk_size, compression)."""
    m = res.manipulator
    lay = res.layout
    log_time = 10**18
    with BagWriter(path, **writer) as bag:
        bag.add_metadata(PACKAGE_RECORD, package_metadata(name, m.to_dict()))
        chans = {t.name: bag.add_topic(t.name, t.type) for t in
                 (topics.PLATFORM_POSE, topics.REFERENCE_POSE, topics.TIP_DEFLECTION,
                  topics.JOINT_STATES) if t.name not in skip}
        d = m.driven_chain - 1
        joints = len(lay.joint_names) - (0 if platform_joint else 1)
        index = list(lay.joints[:joints])
        names = list(lay.joint_names[:joints])
        for res, k, t in ((r, k, t) for r in (res, *then) for k, t in enumerate(r.t)):
            ns = round(t * 1e9)
            effort = [0.0] * (2 * m.n + 1)
            effort[d], effort[m.n + d], effort[-1] = res.actuator[k]
            msgs = {
                topics.PLATFORM_POSE.name: messages.set_pose(
                    messages.new(topics.PLATFORM_POSE), ns, *res.pose[k]),
                topics.REFERENCE_POSE.name: messages.set_pose(
                    messages.new(topics.REFERENCE_POSE), ns, *res.reference[k]),
                topics.TIP_DEFLECTION.name: messages.set_joint_state(
                    messages.new(topics.TIP_DEFLECTION, topics.link_names(m.n)), ns,
                    res.tip_deflection[k], res.tip_rate[k]),
                topics.JOINT_STATES.name: messages.set_joint_state(
                    messages.new(topics.JOINT_STATES, names), ns, res.x[k, index],
                    res.xd[k, index], effort[:joints]),
            }
            for topic, ch in chans.items():
                bag.write(ch, serialize_message(msgs[topic]), log_time=log_time)
            log_time += 1
