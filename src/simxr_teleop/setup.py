from glob import glob

from setuptools import find_packages, setup

package_name = 'simxr_teleop'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/robots', glob('robots/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='SimXR developers',
    maintainer_email='simxr-dev@example.com',
    description='Retargeting of the avatar to a humanoid robot and the safe teleoperation bridge.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'teleop_bridge = simxr_teleop.nodes.teleop_bridge:main',
            'sim_robot = simxr_teleop.nodes.sim_robot_node:main',
        ],
    },
)
