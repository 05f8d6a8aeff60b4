from setuptools import find_packages, setup

package_name = 'gimbal_loop'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        # Holds numba kernels: gimbal_model.jit keys the kernel cache by its sources.
        ('share/ament_index/resource_index/gimbal_kernels', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Founding Engineer',
    maintainer_email='founding.engineer@gimbal-stack.dev',
    description='The closed loop wired once (plant <- controller <- outer loop <- sensors) and '
                'run without DDS: the Python and compiled offline loops, the paper experiments, '
                'studies and Monte Carlo.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'paper_experiments_offline = gimbal_loop.experiments:main',
        'monte_carlo = gimbal_loop.monte_carlo:main',
        'isolation = gimbal_loop.isolation:main',
        'warm_kernels = gimbal_loop.warm_kernels:main',
    ]},
)
