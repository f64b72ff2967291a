"""Guards around ``tpadsl simulate``: bounded options, a device that exists, no temporaries left.

A simulation's length is bounded by the scene (``total_frames`` at most ``MAX_TOTAL_FRAMES``, see
:mod:`tpadsl.scene_limits`) or by ``duration`` (at most ``MAX_DURATION`` seconds); a result is
written into a hidden ``.sim.tmp-PID-RAND`` directory and renamed when complete, so what a killed
run leaves is recognised by its dead pid and removed the next time the scene is simulated.
"""

from __future__ import annotations

import re
from pathlib import Path

from .errors import BackendError
from .files import clean_temporaries
from .limits import MAX_DURATION, check_real

_SIM_TMP = re.compile(r"^\..+\.tmp-(\d+)-[0-9a-f]+$")


def check_sim_options(options: dict) -> dict:
    """``options`` with ``duration`` [s] checked: finite, in (0, MAX_DURATION] (LimitError)."""
    if options.get("duration") is not None:
        options["duration"] = check_real("--duration", options["duration"], 0.0, MAX_DURATION, open_lo=True)
    return options


def prepare_on(sim, *, cache_dir: Path, device: str) -> None:
    """``sim.prepare`` with an unknown device (``cuda:7`` on a machine without it) reported as a
    :class:`BackendError` (exit 1), not an internal error."""
    try:
        sim.prepare(cache_dir=cache_dir, device=device)
    except (ValueError, RuntimeError) as exc:
        if "device" not in str(exc).lower() and "cuda" not in str(exc).lower():
            raise
        raise BackendError(f"{getattr(sim, 'name', 'simulator')}: cannot use device {device!r}: {exc}",
                           hint="see `tpadsl backends` for the devices present") from None


def clean_sim_temporaries(out_dir: Path) -> list[Path]:
    """Remove partial results (``.sim.tmp-PID-*``) of simulations whose process has died."""
    return clean_temporaries(out_dir, only_dead=True, patterns=(_SIM_TMP,))
