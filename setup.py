"""Everything is in pyproject.toml except what it cannot say: ship the top-level ``conf/`` (the one
config tree) inside the wheel as the package data of ``dabi_exp.conf``."""

from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["dabi_exp*"]) + ["dabi_exp.conf"],
    package_dir={"dabi_exp.conf": "conf"},
    package_data={"dabi_exp.conf": ["*.yaml", "*/*.yaml", "*/*/*.yaml"]},
)
