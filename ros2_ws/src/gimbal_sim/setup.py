from glob import glob

from setuptools import find_packages, setup

package_name = 'gimbal_sim'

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
        ('share/' + package_name + '/config/worlds', glob('config/worlds/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Founding Engineer',
    maintainer_email='founding.engineer@gimbal-stack.dev',
    description='Gimbal plant simulator (closed-form or Pinocchio truth dynamics, joint friction, '
                'drive and cable models) with base motion, base IMU, payload IMU and encoder '
                'models; real-time and lockstep modes.',
    license='Apache-2.0',
    entry_points={'console_scripts': ['gimbal_sim_node = gimbal_sim.sim_node:main']},
)
