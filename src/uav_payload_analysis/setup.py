from setuptools import find_packages, setup

package_name = 'uav_payload_analysis'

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
    description='Offline analysis of uav-payload bags: metrics, filter consistency, paper-style figures, animation, report, comparison, export',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'uav_payload_analyze = uav_payload_analysis.cli:main',
        ],
    },
)
