from setuptools import find_packages, setup

package_name = 'uav_payload_sim'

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
    description='Plant simulator of a planar UAV with a cable-suspended payload: the simulated plant and the simulator node',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_node = uav_payload_sim.sim_node:main',
        ],
    },
)
