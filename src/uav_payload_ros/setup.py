from setuptools import find_packages, setup

package_name = 'uav_payload_ros'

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
    description='ROS-side support shared by the nodes of uav-payload: node base class, message classes of the contract, message checks, diagnostics',
    license='Apache-2.0',
)
