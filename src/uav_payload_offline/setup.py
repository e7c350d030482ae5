from setuptools import find_packages, setup

package_name = 'uav_payload_offline'

setup(
    name=package_name,
    version='0.2.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='uav-payload maintainers',
    maintainer_email='maintainers@uav-payload.org',
    description='Offline studies of uav-payload without middleware: the closed loop, its command, the controller comparison and the robustness campaigns on Dask',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'uav_payload_offline = uav_payload_offline.cli:main',
            'uav_payload_compare = uav_payload_offline.compare:main',
            'uav_payload_campaign = uav_payload_offline.campaign_cli:main',
        ],
    },
)
