from setuptools import find_packages, setup

package_name = "top_teleop"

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
        "Teleoperation: human pose sources (file, UDP JSON, keyboard), retargeting to the G1 upper "
        "body, live MotionFrame publishing."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": ["teleop = top_teleop.teleop_node:main"],
    },
)
