"""vel_gripper_common: the vocabulary shared by the driver, the sim, the bring-up and the tests.

``names``, ``modes`` and ``units`` are plain Python; ``qos`` and ``parameters`` import rclpy.
"""

from collections.abc import Callable


def lazy_version(package: str) -> Callable[[str], str]:
    """A module ``__getattr__`` giving ``__version__`` on first use: importlib.metadata
    costs 0.2-0.6 s here, and a package's ``__init__`` runs before its ``__main__`` catches
    the stop signals (vel_gripper_common.process)."""

    def version_attribute(name: str) -> str:
        if name != "__version__":
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        from importlib.metadata import version  # noqa: PLC0415 - the point of the laziness

        return version(package)

    return version_attribute


__getattr__ = lazy_version(__name__)
