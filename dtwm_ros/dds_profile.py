"""The predictor's Fast DDS profile by default, with ``ros2 run`` as with the launch file.

``config/fastdds_camera.xml`` makes the predictor's participant UDP-only with 4 MiB socket
buffers (the file says why). The launch file sets it through ``FASTRTPS_DEFAULT_PROFILES_FILE``;
``ros2 run dtwm_ros predictor`` did not, and stock Fast DDS loses camera frames on the
default reliable camera too: a 30 Hz 640x480 replay into a bare rclpy subscriber (reliable,
keep last 5; ``tools/reliable_camera_replay.py``) lost about 40 % of its frames from 3 to 8
minutes in (3,095 missing, 15,487 received in 10 minutes; two soaks of the predictor lost 3,100
each in the same minutes), and none with the profile (18,609 received). Shorter runs lose
nothing, which is why only a 10-minute soak showed it.

:func:`apply_default` runs before ``rclpy.init`` (the variable is read when the participant is
made). It changes nothing when the user chose: ``FASTRTPS_DEFAULT_PROFILES_FILE`` already set
(the launch file's ``dds_profile:=``), ``DTWM_DDS_PROFILE`` set (a path, or empty for Fast DDS's
defaults), or an RMW other than Fast DDS.

With the package's profile in effect (set here or by the launch file) it also sets
``RMW_FASTRTPS_USE_QOS_FROM_XML=1`` unless that is set already: rmw_fastrtps otherwise replaces
the profile's history memory policy with its own pool, which keeps every payload it ever held
(the profile says why it frees them). The QoS the node asks for in code still wins over the XML;
only the memory policy and the publication mode (the profile keeps rmw_fastrtps's synchronous
one) come from the profile.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import MutableMapping

FASTDDS_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
"""What Fast DDS 2 (Jazzy) reads at start-up."""
CHOICE_ENV = "DTWM_DDS_PROFILE"
"""The user's choice: a profile's path, or empty for Fast DDS's own defaults."""
PROFILE = "fastdds_camera.xml"
XML_QOS_ENV = "RMW_FASTRTPS_USE_QOS_FROM_XML"
"""1: rmw_fastrtps takes the history memory policy and publication mode from the profile."""


def _candidates() -> list[Path]:
    here = Path(__file__).resolve().parent
    candidates = [here.parent / "config" / PROFILE]
    if len(here.parents) > 3:  # <prefix>/lib/python3.X/site-packages/dtwm_ros
        candidates.append(here.parents[3] / "share" / "dtwm_ros" / "config" / PROFILE)
    return candidates


def package_profile() -> Path | None:
    """``config/fastdds_camera.xml`` of this package: the checkout's, or the installed share's
    (``<prefix>/share/dtwm_ros/config``, where ``setup.py`` puts it); None when neither exists."""
    return next((p for p in _candidates() if p.is_file()), None)


def is_package_profile(path: str) -> bool:
    """Whether ``path`` is this package's profile (the checkout's or the installed share's)."""
    try:
        return any(Path(path).resolve() == c.resolve() for c in _candidates() if c.is_file())
    except OSError:
        return False


def apply_default(environ: MutableMapping[str, str] = os.environ) -> str | None:
    """Set ``FASTRTPS_DEFAULT_PROFILES_FILE`` for this process unless the user chose, and with
    the package's profile ``RMW_FASTRTPS_USE_QOS_FROM_XML`` unless set (see the module
    docstring); returns the profile in effect for Fast DDS (None: its defaults)."""
    if "fastrtps" not in environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp"):
        return None
    if FASTDDS_ENV in environ:
        chosen = environ[FASTDDS_ENV]
    elif CHOICE_ENV in environ:
        chosen = environ[CHOICE_ENV]
    else:
        found = package_profile()
        chosen = str(found) if found else ""
    if chosen:
        environ[FASTDDS_ENV] = chosen
        if is_package_profile(chosen):
            environ.setdefault(XML_QOS_ENV, "1")
    return chosen or None
