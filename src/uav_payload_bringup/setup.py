from glob import glob

from setuptools import find_packages, setup

package_name = 'uav_payload_bringup'

setup(
    name=package_name,
    version='0.2.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.json') + glob('config/*.xml')
         + glob('config/*.rviz')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='uav-payload maintainers',
    maintainer_email='maintainers@uav-payload.org',
    description='Bringing the uav-payload suite up: launch file, project launcher, recorder node and demo',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder_node = uav_payload_bringup.recorder_node:main',
            'launch_suite = uav_payload_bringup.launcher:main',
            'demo = uav_payload_bringup.demo:main',
            'composed_suite = uav_payload_bringup.composed:main',
        ],
    },
)
