"""Find node executables through the ament index, as `ros2 run` does: <prefix>/lib/<package>/<executable>."""
from __future__ import annotations

import os
import sys
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_prefix, get_packages_with_prefixes

from cleanbot_tools.errors import UserError


def ensure_ament_prefix() -> None:
    """Put this environment's prefix on AMENT_PREFIX_PATH, so its packages are found without sourcing a setup file.

    The venv is the install prefix of every cleanbot package; a real ROS installation already on the path stays.
    """
    paths = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in paths:
        os.environ["AMENT_PREFIX_PATH"] = os.pathsep.join([sys.prefix, *paths])


def use_large_data_transport() -> None:
    """Point Fast DDS at our shared-memory profile for image streams, unless the user chose a profile already.

    With Fast DDS's default 0.5 MB segment a 640x480 image goes as UDP fragments, and a lost fragment stalls a
    reliable topic for about a second: a lock-step replay of 95 TUM frames took 63 s with it, 10.6 s with ours.
    """
    if "FASTRTPS_DEFAULT_PROFILES_FILE" in os.environ or "FASTDDS_DEFAULT_PROFILES_FILE" in os.environ:
        return
    try:
        from ament_index_python.packages import get_package_share_directory
        profile = Path(get_package_share_directory("cleanbot_tools")) / "fastdds_large_data.xml"
    except (LookupError, ValueError, OSError):
        return
    if profile.is_file():
        os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(profile)


def list_executables(package: str) -> list[str]:
    """Names of the executables a package installs under <prefix>/lib/<package>."""
    lib_dir = Path(_package_prefix(package)) / "lib" / package
    if not lib_dir.is_dir():
        return []
    return sorted(p.name for p in lib_dir.iterdir() if p.is_file() and os.access(p, os.X_OK))


def find_executable(package: str, executable: str) -> Path:
    """Path of one executable of a package; a UserError names what is available when it is not found."""
    path = Path(_package_prefix(package)) / "lib" / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        available = ", ".join(list_executables(package)) or "none"
        raise UserError(f"package '{package}' has no executable '{executable}' (it has: {available})")
    return path


def _package_prefix(package: str) -> str:
    try:
        return get_package_prefix(package)
    except (PackageNotFoundError, KeyError, ValueError):
        known = sorted(get_packages_with_prefixes())
        cleanbot = [name for name in known if name.startswith("cleanbot")]
        hint = f" (cleanbot packages: {', '.join(cleanbot)})" if cleanbot else ""
        prefix_path = os.environ.get("AMENT_PREFIX_PATH", "")
        raise UserError(
            f"package '{package}' not found in the ament index (AMENT_PREFIX_PATH={prefix_path}){hint}"
        ) from None
