"""Range checks of command-line options (``tpadsl/limits.py`` has the numbers): each returns an
error message for bad usage (exit 2), or None."""

from __future__ import annotations

from . import limits as L


def _int_range(flag: str, value, lo: int, hi: int) -> str | None:
    if value is not None and not lo <= value <= hi:
        return f"{flag} must be in [{lo}, {hi}], got {value}"
    return None


def sample_usage_error(args) -> str | None:
    """Why ``tpadsl sample``'s options are unusable, or None."""
    if args.count < 0 or args.start < 0 or args.seed < 0:
        return "--count, --start and --seed must be >= 0"
    if args.start + args.count - 1 > L.MAX_INDEX or args.seed > L.MAX_INDEX:
        return f"scene indices and seeds must be at most {L.MAX_INDEX}"
    return (_int_range("--workers", args.workers, 1, L.max_workers())
            or _int_range("--max-attempts", args.max_attempts, 1, L.MAX_ATTEMPTS))


def render_usage_error(args) -> str | None:
    """Why ``tpadsl render``'s options are unusable, or None."""
    err = (_int_range("--resolution", args.resolution, 1, L.MAX_RESOLUTION)
           or _int_range("--views", args.views, 1, L.MAX_VIEWS)
           or _int_range("--samples", args.samples, 1, L.MAX_SAMPLES))
    if err:
        return err
    if not (args.timeout > 0 and args.timeout < float("inf")):
        return f"--timeout must be a positive number of seconds, got {args.timeout}"
    return None


def parse_frames(text: str | None) -> slice | None:
    """``START:STOP[:STEP]`` as a slice (0 <= START < STOP, STEP >= 1; START and STOP may be
    left out); ValueError with the reason otherwise."""
    if text is None:
        return None
    parts = text.split(":")
    if len(parts) not in (2, 3):
        raise ValueError(f"--frames must be START:STOP[:STEP], got {text!r}")
    try:
        start, stop, step = (int(p) if p else None for p in parts + [""] * (3 - len(parts)))
    except ValueError:
        raise ValueError(f"--frames must be START:STOP[:STEP] with integers, got {text!r}") from None
    if step is not None and step < 1:
        raise ValueError(f"--frames: STEP must be >= 1, got {step}")
    if (start is not None and start < 0) or (stop is not None and stop < 1):
        raise ValueError(f"--frames: START must be >= 0 and STOP >= 1, got {text!r}")
    if start is not None and stop is not None and stop <= start:
        raise ValueError(f"--frames: STOP must be greater than START, got {text!r}")
    return slice(start, stop, step)
