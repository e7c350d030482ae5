from setuptools import find_packages, setup

package_name = 'uav_payload_core'

setup(
    name=package_name,
    version='0.2.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['config/*.yaml', 'config/*.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='uav-payload maintainers',
    maintainer_email='maintainers@uav-payload.org',
    description='ROS-free core of uav-payload: state layout, model, checks, parameter declarations, config, command conversion, scenarios, the interface contract and the bag format',
    license='Apache-2.0',
)
