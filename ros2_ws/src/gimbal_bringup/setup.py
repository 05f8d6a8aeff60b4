from setuptools import find_packages, setup

package_name = 'gimbal_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', ['config/fastdds_discovery.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Founding Engineer',
    maintainer_email='founding.engineer@gimbal-stack.dev',
    description='Bring-up of the gimbal servo stack: simulator, controller and stabilizer '
                'composed in one process and one executor.',
    license='Apache-2.0',
    entry_points={'console_scripts': ['gimbal_stack = gimbal_bringup.composed:main']},
)
