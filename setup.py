from glob import glob

from setuptools import find_packages, setup

package_name = 'water_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    # The BEM radiation table (scripts/radiation_tables.py) read by water_sim.surfaces.radiation.
    package_data={'water_sim.surfaces': ['data/radiation_coefficients.npz']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config',
         sorted(glob('config/*.yaml')) + sorted(glob('config/*.xml'))),
        ('share/' + package_name + '/config/sros2', sorted(glob('config/sros2/*.xml'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='water_sim maintainers',
    maintainer_email='water_sim@example.com',
    description='Water simulation for ROS 2 (ocean, pools, particles, floating bodies, caustics).',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'ocean_node = water_sim.ros.ocean_node:main',
            'test_scene = water_sim.scene.__main__:main',
        ],
    },
)
