"""Architecture rules of DESIGN.md that a refactoring could silently break."""
import subprocess
import sys


def test_model_and_study_never_import_rclpy():
    # "The model holds no ROS": importing and running the physics must not load rclpy.
    code = ("import sys; from rpr_flex_ros import study, metrics; "
            "from rpr_flex_ros.model import params, solver, minimal; "
            "solver.simulate(params.load('1rpr'), 0.002, 1000.0); "
            "print('rclpy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_the_topic_contract_is_plain_data_and_every_profile_comes_from_it():
    # topics.py names each topic's QoS without rclpy; nodes/qos.py converts it (one truth):
    # the latched command is transient local in both, the state topics volatile.
    code = ("import sys; from rpr_flex_ros import topics; print('rclpy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    from rclpy.qos import DurabilityPolicy
    from rpr_flex_ros import topics
    from rpr_flex_ros.nodes import qos
    for t in topics.ALL:
        want = DurabilityPolicy.TRANSIENT_LOCAL if t.qos.latched else DurabilityPolicy.VOLATILE
        assert qos.publisher(t).durability == qos.subscriber(t).durability == want, t.name
    assert topics.ACTUATOR_COMMAND.qos.latched and not topics.PLATFORM_POSE.qos.latched
