from setuptools import find_packages, setup

package_name = 'gimbal_mavlink'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Founding Engineer',
    maintainer_email='founding.engineer@gimbal-stack.dev',
    description='MAVLink gimbal protocol v2 endpoint (a gimbal manager) in front of the stack.',
    license='Apache-2.0',
    entry_points={'console_scripts': ['mavlink_gimbal = gimbal_mavlink.mavlink_node:main']},
)
