from setuptools import find_packages, setup

package_name = 'gimbal_ros'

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
    description='Shared ROS 2 adapter layer of the gimbal nodes: parameter schemas, CDR codecs, '
                'message validation, QoS, diagnostics, the runtime (executor, clean stop).',
    license='Apache-2.0',
    entry_points={'console_scripts': []},
)
