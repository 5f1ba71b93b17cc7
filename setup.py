"""Packaging beyond what pyproject.toml can declare: the repository's top-level
``configs/`` (the repository's layout) ships inside the wheel as ``sim/configs``,
where :func:`sim.config.configs_dir` finds it with importlib.resources when there
is no checkout. Everything else is in pyproject.toml."""

from setuptools import find_packages, setup

setup(
    packages=[*find_packages(include=["chute", "chute.*", "flightsw", "flightsw.*", "sim",
                                      "sim.*", "hil", "hil.*"]), "sim.configs"],
    package_dir={"sim.configs": "configs"},
    package_data={"sim.configs": ["*/*.toml", "*/*/*.toml", "*/*/*.csv", "*/*.csv"]},
)
