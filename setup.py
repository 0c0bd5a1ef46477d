"""ament_python package: robust H-infinity path tracking for differential-drive robots."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'robust_tracker'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'bench']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*')),
    ],
    # ROS users get their dependencies from package.xml (rosdep/apt); install_requires stays
    # empty so that `colcon build` on an apt Jazzy never pulls a second rclpy from PyPI.
    # Outside ROS, `pip install -r requirements.txt -e .` installs the pinned PyPI set.
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='robust_tracker developers',
    maintainer_email='robust-tracker@example.org',
    description='Robust H-infinity path tracking and leader following for differential-drive robots '
                '(Pioneer 2DX), after the mixed-sensitivity design of the seed paper.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'design_controller = robust_tracker.design.cli:main',
            'tracker_node = robust_tracker.nodes.tracker_node:main',
            'pioneer_sim_node = robust_tracker.nodes.pioneer_sim_node:main',
            'leader_follower_node = robust_tracker.nodes.leader_follower_node:main',
            'reference_publisher = robust_tracker.nodes.reference_publisher:main',
            'bag_record = robust_tracker.bags.record:main',
            'bag_play = robust_tracker.bags.play:main',
            'bag_report = robust_tracker.bags.report:main',
            'identify_base = robust_tracker.bags.identify_base:main',
            'formation_node = robust_tracker.nodes.formation_node:main',
        ],
    },
)
