"""Ctrl-C and SIGTERM turned into a clean stop at the next point where a run can be resumed.

Python raises KeyboardInterrupt wherever the main thread happens to be when SIGINT arrives --
in the middle of writing an output row, say -- and a run stopped there has only its last
periodic checkpoint to resume from (none at all before the first). Inside ``with StopRequest()
as stop`` SIGINT and SIGTERM only *record* the request; the stepping loop of
:func:`granfab_dem.runner.run_programs` looks at it where it takes checkpoints, writes one and
raises :class:`Interrupted`. A second signal stops at once (KeyboardInterrupt), for a run that
does not reach that point soon enough. Outside the main thread (a dask worker) the handlers
cannot be installed and the object does nothing. Nothing numerical reads the request, so an
uninterrupted run is unchanged.
"""

from __future__ import annotations

import signal
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """A run stopped by a signal; ``resumable`` when a checkpoint was written just before.

    Args:
        where: where the run stopped, in words.
        checkpoint: the checkpoint sidecar written, or None (nothing to resume).
        signum: the signal that asked for the stop.
        hint: what to type to continue (the command line adds it).
    """

    def __init__(self, where: str, checkpoint=None, signum: int | None = None,
                 hint: str = "") -> None:
        self.where = where
        self.checkpoint = checkpoint
        self.signum = signum
        name = signal.Signals(signum).name if signum else "a signal"
        if checkpoint is not None:
            text = f"{name} {where}: checkpoint written to {checkpoint}"
        else:
            text = f"{name} {where}: no checkpoint exists yet, nothing to resume"
        super().__init__(f"{text}; {hint}" if hint else text)

    @property
    def resumable(self) -> bool:
        return self.checkpoint is not None


class StopRequest:
    """A context manager that records SIGINT / SIGTERM instead of raising (module docstring)."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous: dict[int, object] = {}

    @property
    def requested(self) -> bool:
        return self.signum is not None

    def _handle(self, signum, frame) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt  # asked twice: stop now
        self.signum = signum

    def raise_if_requested(self, where: str, checkpoint=None) -> None:
        """Raise :class:`Interrupted` if a signal was caught (``checkpoint``: just written)."""
        if self.signum is not None:
            raise Interrupted(where, checkpoint, self.signum)

    def __enter__(self) -> StopRequest:
        if threading.current_thread() is threading.main_thread():
            for sig in SIGNALS:
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> bool:
        for sig, previous in self._previous.items():
            signal.signal(sig, previous)
        self._previous.clear()
        return False
