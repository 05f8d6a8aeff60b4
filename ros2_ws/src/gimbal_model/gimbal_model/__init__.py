"""ROS-free model of the two-axis camera gimbal (kinematics, dynamics, regressor, truth model).

Importing this package never imports rclpy; the ROS nodes of the other packages adapt it.
"""
from .errors import GimbalModelError, InvalidParameterError, SingularityError
from .params import JOINT_NAMES, GimbalParams, JointParams, LinkParams, load_params

__all__ = ['GimbalModelError', 'InvalidParameterError', 'SingularityError', 'JOINT_NAMES',
           'GimbalParams', 'JointParams', 'LinkParams', 'load_params']
