from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'cover_planner'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=['cover_planner', 'cover_planner.*', 'cover_sim']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml')),
    ],
    # the pip route; the ROS route reads package.xml (rclpy and the messages come from ROS)
    install_requires=['setuptools', 'numpy', 'scipy', 'matplotlib', 'rosbags'],
    zip_safe=True,
    maintainer='cover_planner maintainers',
    maintainer_email='cover-planner@example.com',
    description='Least-peak-acceleration cover trajectories, PID control and a motor sim',
    license='Apache-2.0',
    python_requires='>=3.11',  # enum.StrEnum
    entry_points={
        'console_scripts': [
            'cover-plan = cover_planner.cli:main',
            'planner = cover_planner.ros.planner_node:main',
            'controller = cover_planner.ros.controller_node:main',
            'sim = cover_sim.sim_node:main',
            'cover-demo = cover_sim.demo:main',
            'cover-system = cover_sim.system_node:main',
            'cover-record = cover_planner.ros.record_node:main',
            'cover-identify = cover_planner.identify_cli:main',
        ],
    },
)
