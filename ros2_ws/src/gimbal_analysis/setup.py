from glob import glob

from setuptools import find_packages, setup

package_name = 'gimbal_analysis'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.json')),
        ('share/' + package_name + '/config/scenarios', glob('config/scenarios/*.yaml')),
        ('share/' + package_name + '/config/overlays', glob('config/overlays/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Founding Engineer',
    maintainer_email='founding.engineer@gimbal-stack.dev',
    description='Bag recording, recovery and analysis of the gimbal stack (metrics, plots, '
                'reports).',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'bag_recorder = gimbal_analysis.recorder_node:main',
        'scenario_commander = gimbal_analysis.commander_node:main',
        'analyze_bag = gimbal_analysis.analyze:main',
        'reindex_bag = gimbal_analysis.bag_recovery:main',
        'replay_controller = gimbal_analysis.replay_controller:main',
        'bag_player = gimbal_analysis.bag_player:main',
        'gimbal_view = gimbal_analysis.view_node:main',
        'render_urdf = gimbal_analysis.urdf_render:main',
    ]},
)
