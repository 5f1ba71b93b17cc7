"""Packaging beyond what pyproject.toml can declare: the repository's top-level
``configs/`` (the repository's layout) ships inside the wheel as ``sim/configs``,
where :func:`sim.config.configs_dir` finds it with importlib.resources when there
is no checkout; ``flightsw/c``'s C sources ship inside ``flightsw`` (``sim.ccore``
compiles them where the package runs). Everything else is in pyproject.toml."""

from setuptools import find_packages, setup

setup(
    packages=[*find_packages(include=["chute", "chute.*", "flightsw", "flightsw.*", "sim",
                                      "sim.*", "hil", "hil.*"]), "sim.configs"],
    package_dir={"sim.configs": "configs"},
    package_data={"sim.configs": ["*/*.toml", "*/*/*.toml", "*/*/*.csv", "*/*.csv"],
                  # the trigger in C: its sources, built on the machine that runs it
                  "flightsw": ["c/*.c", "c/*.h"]},
)
