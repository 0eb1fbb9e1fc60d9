"""The typed seam between the teleop loop and whatever reads or commands it: snapshots out
(:mod:`app.seam.snapshot`), operator commands in (:mod:`app.seam.commands`).

It sits below ``app.teleop`` and above the stage packages, so ``app.record``, ``app.ui``
and ``app.bench`` take these values typed without importing the loop.
"""
