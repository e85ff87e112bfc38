"""Python packaging for catkin_python_setup(): the pure library and the ROS adapters."""
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

setup(**generate_distutils_setup(
    packages=["cw1", "cw1.checking", "cw1.cohort", "cw1_ros", "cw1_ros.checker", "cw1_ros.cohort"],
    package_dir={"cw1": "cw1", "cw1_ros": "src/cw1_ros"},
    # the default rubric of grade_cohort.py
    package_data={"cw1.cohort": ["rubric.yaml"]},
))
