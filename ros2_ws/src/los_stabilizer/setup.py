from glob import glob

from setuptools import find_packages, setup

package_name = 'los_stabilizer'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        # Holds numba kernels: gimbal_model.jit keys the kernel cache by its sources.
        ('share/ament_index/resource_index/gimbal_kernels', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Founding Engineer',
    maintainer_email='founding.engineer@gimbal-stack.dev',
    description='Outer loop: slew trajectories (trapezoid, Ruckig s-curve), the gimbal manager, '
                'and LOS stabilization: indirect from the base IMU, direct and hybrid from the '
                'payload gyro.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'los_stabilizer_node = los_stabilizer.stabilizer_node:main']},
)
