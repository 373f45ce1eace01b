from setuptools import find_packages, setup

package_name = "top_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={"top_bringup": ["graphs/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        (
            "share/" + package_name + "/graphs",
            ["top_bringup/graphs/sim_hold.yaml", "top_bringup/graphs/pipeline.yaml", "top_bringup/graphs/teleop.yaml"],
        ),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="TOP maintainers",
    maintainer_email="maintainers@top-robotics.dev",
    description="Graph launcher, graph configs, and the `top` command line of the TOP stack.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": ["top = top_bringup.cli:main", "viz = top_bringup.viz_node:main"],
    },
)
