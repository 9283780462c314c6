"""The n-RPR model: parameters, modes, kinematics, the DAE and its compiled C kernel (no ROS).

A regular package (not a namespace one) so that find_packages in setup.py ships it in a
non-editable install (`pip install .`, colcon), together with the kernel's shared object."""
