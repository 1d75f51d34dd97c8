"""Compile a command's driver modules on the other core while it does something else.

The demo knows from the start which driver modules it will need (one per law and integrator
family, tens of seconds of compiling each on a cold cache); the DEM run comes first and keeps
one core busy. :func:`background` starts a second process that compiles the listed modules into
numba's cache meanwhile, and :func:`compile_jobs` lets the first process take the ones the
second has not started. The lock files of :mod:`granfab.compiling` keep the two from compiling
one module twice; a drive that reaches a module still being compiled waits for it.

Run as ``python -m granfab.driver.background JOB ...`` (a job: ``law:family`` or the JSON of
:meth:`CompileJob.argument`) it is that second process.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field

from granfab.compiling import cold, locked
from granfab.driver.codegen import kernels_for
from granfab.laws import get_law


@dataclass(frozen=True)
class CompileJob:
    """One driver module: a registered law (with its options) and an integrator family
    (``"explicit"`` or ``"other"``, :data:`granfab.driver.codegen.FAMILIES`)."""

    law: str
    family: str = "explicit"
    options: Mapping[str, object] = field(default_factory=dict)

    def argument(self) -> str:
        """The job as one command-line argument of the background process."""
        return json.dumps({"law": self.law, "family": self.family,
                           "options": dict(self.options)}, sort_keys=True)

    @classmethod
    def parse(cls, text: str) -> CompileJob:
        if text.lstrip().startswith("{"):
            d = json.loads(text)
            return cls(d["law"], d.get("family", "explicit"), d.get("options", {}))
        law, _, fam = text.partition(":")
        return cls(law, fam or "explicit")

    def module(self):
        """(law, generated driver module) of this job."""
        law = get_law(self.law, **dict(self.options))
        return law, kernels_for(law, self.family)


def usable_cores() -> int:
    """CPU cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def is_cold(job: CompileJob) -> bool:
    """True when ``job``'s driver module is not in numba's cache yet."""
    return cold(job.module()[1].drive_point)


def compile_jobs(jobs: Iterable[CompileJob]) -> list[CompileJob]:
    """Compile every job whose module is cold and not being compiled by another process;
    return the jobs this process compiled."""
    from granfab.driver.run import warm_module

    done = []
    for job in jobs:
        law, mod = job.module()
        if not cold(mod.drive_point):
            continue
        with locked(mod) as mine:
            if mine and cold(mod.drive_point):
                warm_module(mod, law, job.family)
                done.append(job)
    return done


@contextlib.contextmanager
def background(jobs: Iterable[CompileJob]) -> Iterator[subprocess.Popen | None]:
    """Compile ``jobs`` in a second process while the block runs: on a machine with at least
    two cores, when some job is cold, unless ``GRANFAB_BACKGROUND_COMPILE=0``.

    The process ends with the block; if it is still compiling then it is stopped, and what it
    had not finished is compiled by whoever needs it next."""
    jobs = list(jobs)
    proc = None
    if (usable_cores() >= 2 and os.environ.get("GRANFAB_BACKGROUND_COMPILE") != "0"
            and any(is_cold(j) for j in jobs)):
        proc = subprocess.Popen(
            [sys.executable, "-m", "granfab.driver.background", *(j.argument() for j in jobs)],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        yield proc
    finally:
        if proc is not None and proc.poll() is None:
            proc.terminate()
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(timeout=10)


def main(argv: list[str] | None = None) -> int:
    """The background compiler: compile each job given on the command line, in order."""
    compile_jobs(CompileJob.parse(a) for a in (sys.argv[1:] if argv is None else argv))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
