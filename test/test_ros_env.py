"""The domain allocator: two processes on this machine never hold the same ROS domain."""
import subprocess
import sys

from rpr_flex_ros.ros_env import DOMAIN_IDS, Domain

CHILD = "from rpr_flex_ros.ros_env import Domain; d = Domain(); print(d.id, d.held)"


def test_a_held_domain_is_never_handed_out_again():
    # Hold every id this process can get (other suites on the machine may hold some), free
    # one: a claim in another process must get that one (or one nobody here holds).
    claims = [Domain() for _ in DOMAIN_IDS]
    try:
        held = [d for d in claims if d.held]
        assert len({d.id for d in held}) == len(held) > 1
        freed = held.pop()
        freed.release()
        out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True,
                             check=True).stdout.split()
        assert out[1] == "True" and int(out[0]) not in {d.id for d in held}
    finally:
        for d in claims:
            d.release()
