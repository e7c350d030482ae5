from setuptools import find_packages, setup

package_name = 'uav_payload_estimation'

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
    description='H-infinity Kalman filter of a planar UAV with a suspended payload: the filter, its sequencing and the estimator node',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'estimator_node = uav_payload_estimation.estimator_node:main',
        ],
    },
)
