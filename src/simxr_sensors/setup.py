from glob import glob

from setuptools import find_packages, setup

package_name = 'simxr_sensors'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/config/rigs', glob('config/rigs/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='SimXR developers',
    maintainer_email='simxr-dev@example.com',
    description='Headset ingestion, calibration, bag playback and recording.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'bag_player = simxr_sensors.nodes.bag_player:main',
            'bag_recorder = simxr_sensors.nodes.bag_recorder:main',
            'headset_ingest = simxr_sensors.nodes.headset_ingest:main',
        ],
        'simxr.commands': [
            'bag = simxr_sensors.cli_bag:register',
        ],
    },
)
