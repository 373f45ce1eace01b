from setuptools import find_packages, setup

package_name = "top_sim_bridge"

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
        "MuJoCo simulated Unitree G1 driver node: 500 Hz PD, lockstep and realtime modes, stability"
        " metrics, watchdog and safety."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": ["sim_bridge = top_sim_bridge.sim_bridge_node:main"],
    },
)
