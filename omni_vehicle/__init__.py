"""omni_vehicle: simulation of a holonomic omnidirectional vehicle on OCILOW wheel pods.

The ROS-free model lives in :mod:`omni_vehicle.model`; ROS 2 nodes in :mod:`omni_vehicle.nodes`.
"""

__version__ = "0.1.0"
