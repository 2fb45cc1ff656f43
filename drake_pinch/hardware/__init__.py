"""The controller on a hand across a process boundary, over LCM (docs/hardware.md).

- :mod:`.interface`: the channels, the message types (Drake's ``lcmt_iiwa_status`` /
  ``lcmt_iiwa_command``, torque-only, six joints), the LCM URL check.
- :mod:`.standin`: ``drake-pinch hardware``, a scenario's plant as a hand that publishes its
  joint status and applies the latest torque command, with a watchdog.
- :mod:`.control`: ``drake-pinch control``, the unchanged PinchController with the scenario's
  digital loop, fed by the status and publishing the commands.
- :mod:`.hil`: ``drake-pinch hil``, both as separate processes over a loopback URL, compared
  with the same scenario simulated in one diagram.
"""

from .interface import (
    COMMAND_CHANNEL,
    NUM_JOINTS,
    STATUS_CHANNEL,
    HardwareError,
    Timing,
    check_lcm_url,
)

__all__ = ["COMMAND_CHANNEL", "NUM_JOINTS", "STATUS_CHANNEL", "HardwareError", "Timing",
           "check_lcm_url"]
