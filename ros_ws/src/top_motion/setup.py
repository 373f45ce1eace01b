from setuptools import find_packages, setup

package_name = "top_motion"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="TOP maintainers",
    maintainer_email="maintainers@top-robotics.dev",
    description=(
        "Upper-body motion datasets as rosbag2 (MCAP) bags: generator, loader, bag_player and bag_recorder nodes."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "bag_player = top_motion.bag_player_node:main",
            "bag_recorder = top_motion.bag_recorder_node:main",
        ],
    },
)
