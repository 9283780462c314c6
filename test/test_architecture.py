"""Architecture rules of DESIGN.md that a refactoring could silently break."""
import subprocess
import sys


def test_model_and_study_never_import_rclpy():
    # "The model holds no ROS": importing and running the physics must not load rclpy.
    code = ("import sys; from rpr_flex_ros import study, metrics; "
            "from rpr_flex_ros.model import params, solver, minimal; "
            "from rpr_flex_ros.control import command, laws, loop, reference; "
            "solver.simulate(params.load('1rpr'), 0.002, 1000.0); "
            "print('rclpy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
