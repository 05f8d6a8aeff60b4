from glob import glob

from setuptools import find_packages, setup

package_name = 'gimbal_control'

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
    description='Inner-loop torque controller of the gimbal: inverse dynamics, robust inverse '
                'dynamics and Slotine-Li adaptive laws, switchable at run time.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'gimbal_controller_node = gimbal_control.controller_node:main']},
)
