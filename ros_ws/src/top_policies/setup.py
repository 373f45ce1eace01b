from setuptools import find_packages, setup

package_name = "top_policies"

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
        "Learned components of TOP: beta-VAE motion prior, lower-body balance policy, time "
        "optimization policy; training, ONNX export, and their nodes."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "motion_encoder = top_policies.motion_encoder_node:main",
            "time_optimizer = top_policies.time_optimizer_node:main",
            "lower_body_policy = top_policies.lower_body_policy_node:main",
            "upper_body_tracker = top_policies.upper_body_tracker_node:main",
        ],
    },
)
