"""Controllers for effort actuation (rclpy-free): the plugin contract and its loading, the
guarded runner, the laws pd and tip, their references (rigid inverse kinematics, rigid-model
feedforward) and the offline closed loop."""

UPDATE_TIMEOUT = 10.0  # s of wall time one plugin update may run before its watchdog ends the run
# how a closed loop runs its plugin: in the simulator's own loop (its parameter controller), or
# in controller_node, over topics in lockstep (launch loop:=, launcher and closedloop --loop)
IN_PROCESS = "in-process"
LOOPS = (IN_PROCESS, "lockstep")
