"""Everything is in pyproject.toml except what it cannot say: ship the top-level ``conf/`` (the one
config tree) inside the wheel as the package data of ``dabi_exp.conf``, and the Hydra launcher plugin
in the ``hydra_plugins`` namespace (``hydra/launcher=slurm``)."""

from setuptools import find_namespace_packages, find_packages, setup

setup(
    packages=(find_packages(include=["dabi_exp*"]) + ["dabi_exp.conf"]
              + find_namespace_packages(include=["hydra_plugins.*"])),
    package_dir={"dabi_exp.conf": "conf"},
    package_data={"dabi_exp.conf": ["*.yaml", "*/*.yaml", "*/*/*.yaml"]},
)
