"""Profiles survive ``kill -9``: 20 child processes saving a profile in a loop are each
killed at a random moment; every time both the profile and its ``.bak`` load, and the next
save leaves no temporary file behind."""

from __future__ import annotations

import contextlib
import os
import random
import signal
import subprocess
import sys
import time
from dataclasses import replace

import pytest
from conftest import REPO_ROOT

from app.config import DEFAULT_PROFILE
from app.durable import stale_temps
from app.geometry.profile import CalibrationProfile

SAVERS = """
import os, sys
from dataclasses import replace
from app.geometry.profile import CalibrationProfile
profile = CalibrationProfile.load(sys.argv[1])
versions = [replace(profile, workspace=replace(profile.workspace, scale=k))
            for k in (1.5, 2.5, 3.5)]
for _ in sys.stdin:                # one saver process per line, forked from this one
    pid = os.fork()
    if pid == 0:
        i = 0
        while True:
            versions[i % 3].save(sys.argv[2])
            i += 1
    print(pid, flush=True)
    os.waitpid(pid, 0)
    print("gone", flush=True)
"""
"""Forks a process that saves a profile in a loop for each line read and prints its pid,
then "gone" once it is dead (the imports are paid once, not by each of the 20 savers)."""


@pytest.mark.slow
def test_profile_and_bak_survive_kill_9_during_saves(tmp_path) -> None:
    path = tmp_path / "rig.yaml"
    base = CalibrationProfile.load(DEFAULT_PROFILE)
    base.save(path)
    replace(base, workspace=replace(base.workspace, scale=1.0)).save(path)  # a .bak exists
    bak = path.with_name(path.name + ".bak")
    rng = random.Random(8)
    left_behind = 0
    forker = subprocess.Popen([sys.executable, "-c", SAVERS, str(DEFAULT_PROFILE), str(path)],
                              cwd=REPO_ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              text=True, env={**os.environ, "PYTHONPATH": str(REPO_ROOT)})
    saver = None
    try:
        for _ in range(20):
            forker.stdin.write("save\n")
            forker.stdin.flush()
            saver = int(forker.stdout.readline())
            time.sleep(rng.uniform(0.0, 0.3))  # time passing: killed at a random moment
            os.kill(saver, signal.SIGKILL)
            assert forker.stdout.readline().strip() == "gone"
            saver = None                                  # dead and reaped
            for saved in (path, bak):                     # both whole, both valid profiles
                assert CalibrationProfile.load(saved).workspace.scale in (1.0, 1.5, 2.0, 2.5,
                                                                          3.5)
            left_behind += bool(stale_temps(path))
            base.save(path)                               # the next save cleans up
            assert stale_temps(path) == []
    finally:
        if saver is not None:              # not reaped yet: none left saving on a failure
            with contextlib.suppress(ProcessLookupError):
                os.kill(saver, signal.SIGKILL)
        forker.kill()
        forker.wait(timeout=10)
    print(f"{left_behind} of 20 kills left a temporary file (removed by the next save)")
