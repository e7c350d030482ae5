from setuptools import find_packages, setup

package_name = 'uav_payload_control'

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
    description='Nonlinear H-infinity controller of a planar UAV with a suspended payload, LQR and NMPC baselines, and the controller node',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'controller_node = uav_payload_control.controller_node:main',
        ],
        # the laws (uav_payload_core.parameters.LAWS_GROUP): a new law is its module and one line here
        'uav_payload.laws': [
            'hinf = uav_payload_control.hinf:LAW',
            'lqr = uav_payload_control.lqr:LAW',
            'nmpc = uav_payload_control.nmpc:LAW',
            'geometric = uav_payload_control.cascade:GEOMETRIC',
            'swing_damper = uav_payload_control.cascade:SWING_DAMPER',
        ],
    },
)
